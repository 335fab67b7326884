// The part of a payload after its header, shared by the triangle and the
// point payloads: zstd over the concatenated streams when it saves bytes, and
// the checks an untrusted compressed body gets before it is inflated.
// Internal to tessera_dataset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tessera::dataset::detail {

// `body` compressed at `level` into `out`; false with a reason on a zstd
// error. The caller keeps `out` only when it is smaller than `body`.
bool compressBody(const std::vector<std::uint8_t>& body, int level, std::vector<std::uint8_t>& out, std::string& error);

// The `body_size` bytes of streams that follow a `header_bytes` header:
// `src` itself when not compressed (its size must be exactly body_size),
// else a single zstd frame that states its size, with nothing after it,
// inflated into `inflated`. Error offsets count from the payload's start.
bool payloadBody(const std::uint8_t* src, std::size_t src_size, std::uint64_t body_size, bool zstd,
                 std::size_t header_bytes, std::vector<std::uint8_t>& inflated, const std::uint8_t*& body,
                 std::string& error);

}  // namespace tessera::dataset::detail
