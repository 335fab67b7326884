// The byte form of an HDF5 listing and read options that the hdf5_plan fuzz
// target decodes and make_corpus writes (input/hdf5_point_source.h):
//
//   options   u8 group count, that many names; a name (the scalar, "" for
//             the default)
//   groups    u8 count, that many names (the root's groups)
//   datasets  u8 count, each: name (group), name (dataset), u8 rank (low 3
//             bits), rank x u64 dims, u8 class (Hdf5Class, modulo 5),
//             u8 element bytes
//   header    u8 count, that many u64 (NumPart_ThisFile)
//
// A name is a u8: an index into kNames below, or 0xff followed by a u8
// length and that many bytes. All numbers little-endian. Input that ends
// early ends the listing there (every later field is empty), so any bytes
// decode.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "input/hdf5_point_source.h"

namespace tessera::fuzz {

// The names a snapshot's listing is made of: the fuzzer combines them far
// sooner than it would spell them.
inline const std::vector<std::string>& hdf5Names() {
  static const std::vector<std::string> names = {
      "",           "PartType0",   "PartType1",  "PartType2", "PartType3",      "PartType4",  "PartType5",
      "Header",     "Coordinates", "Density",    "Masses",    "InternalEnergy", "Potential",  "SmoothingLength",
      "Velocities", "ParticleIDs", "/PartType1", "Tracers",   "PartType9",      "PartType10",
  };
  return names;
}
constexpr std::uint8_t kRawName = 0xff;

class Hdf5ListingDecoder {
 public:
  Hdf5ListingDecoder(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  void decode(Hdf5Listing& listing, Hdf5PointOptions& options) {
    for (std::uint8_t n = byte(); n > 0 && more(); --n) options.groups.push_back(name());
    options.scalar = name();
    for (std::uint8_t n = byte(); n > 0 && more(); --n) listing.groups.push_back(name());
    for (std::uint8_t n = byte(); n > 0 && more(); --n) {
      Hdf5DatasetInfo d;
      d.group = name();
      d.name = name();
      for (int rank = byte() & 7; rank > 0; --rank) d.dims.push_back(u64());
      d.type_class = static_cast<Hdf5Class>(byte() % 5);
      d.type_bytes = byte();
      listing.datasets.push_back(std::move(d));
    }
    for (std::uint8_t n = byte(); n > 0 && more(); --n) listing.num_part_this_file.push_back(u64());
  }

 private:
  bool more() const { return pos_ < size_; }
  std::uint8_t byte() { return more() ? data_[pos_++] : 0; }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t{byte()} << (8 * i);
    return v;
  }
  std::string name() {
    const std::uint8_t tag = byte();
    if (tag != kRawName) return hdf5Names()[tag % hdf5Names().size()];
    std::string s;
    for (std::uint8_t n = byte(); n > 0 && more(); --n) s.push_back(static_cast<char>(byte()));
    return s;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// The bytes that decode to `listing` and `options` (make_corpus).
inline std::vector<std::uint8_t> encodeHdf5Listing(const Hdf5Listing& listing, const Hdf5PointOptions& options) {
  std::vector<std::uint8_t> b;
  const auto u64 = [&](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  const auto name = [&](const std::string& s) {
    const auto& names = hdf5Names();
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == s) {
        b.push_back(static_cast<std::uint8_t>(i));
        return;
      }
    }
    b.push_back(kRawName);
    b.push_back(static_cast<std::uint8_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  };
  b.push_back(static_cast<std::uint8_t>(options.groups.size()));
  for (const std::string& g : options.groups) name(g);
  name(options.scalar);
  b.push_back(static_cast<std::uint8_t>(listing.groups.size()));
  for (const std::string& g : listing.groups) name(g);
  b.push_back(static_cast<std::uint8_t>(listing.datasets.size()));
  for (const Hdf5DatasetInfo& d : listing.datasets) {
    name(d.group);
    name(d.name);
    b.push_back(static_cast<std::uint8_t>(d.dims.size()));
    for (std::uint64_t v : d.dims) u64(v);
    b.push_back(static_cast<std::uint8_t>(d.type_class));
    b.push_back(static_cast<std::uint8_t>(d.type_bytes));
  }
  b.push_back(static_cast<std::uint8_t>(listing.num_part_this_file.size()));
  for (std::uint64_t v : listing.num_part_this_file) u64(v);
  return b;
}

}  // namespace tessera::fuzz
