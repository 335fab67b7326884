// The dataset codecs' names for the shared little-endian helpers
// (common/byte_io.h). Internal to tessera_dataset.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/byte_io.h"

namespace tessera::dataset::detail {

using tessera::ByteWriter;

template <typename T>
T load(const std::uint8_t* p, std::size_t offset) {
  return loadLittleEndian<T>(p, offset);
}

}  // namespace tessera::dataset::detail
