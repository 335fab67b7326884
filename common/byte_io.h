// Little-endian, field-by-field encoding shared by the wire protocol and the
// dataset codecs: formats written this way read the same on every host.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

namespace tessera {

static_assert(std::endian::native == std::endian::little,
              "the protocol and dataset codecs assume a little-endian host");

// Appends values to `out` as their little-endian bytes.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  template <typename T>
  void put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    std::uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    out_.insert(out_.end(), bytes, bytes + sizeof(T));
  }
  void putBytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out_.insert(out_.end(), b, b + n);
  }
  void putZeros(std::size_t n) { out_.insert(out_.end(), n, std::uint8_t{0}); }
  std::size_t size() const { return out_.size(); }

 private:
  std::vector<std::uint8_t>& out_;
};

// Reads a value at an absolute offset; the caller has checked the size.
template <typename T>
T loadLittleEndian(const std::uint8_t* p, std::size_t offset) {
  static_assert(std::is_arithmetic_v<T>);
  T value;
  std::memcpy(&value, p + offset, sizeof(T));
  return value;
}

}  // namespace tessera
