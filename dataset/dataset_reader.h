// Reads a dataset directory (dataset_format.h) treating every byte as
// untrusted: open() validates the whole hierarchy file and the pack files'
// sizes; decodeLevel() checks a payload's checksum before decoding it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dataset/dataset_format.h"
#include "dataset/payload_codec.h"
#include "dataset/point_payload.h"

namespace tessera::dataset {

// The header flags of `dir`/hierarchy.tsh (kPoints, ...), from its first 8
// bytes alone, magic checked: what a dataset holds, without reading or
// validating the rest (open() does that). False when it cannot tell.
bool readDatasetFlags(const std::string& dir, std::uint16_t& flags);

// After a successful open(), hierarchy() and readLevel() may be called from
// several threads at once (readLevel uses pread on shared descriptors).
class DatasetReader {
 public:
  DatasetReader() = default;
  ~DatasetReader();
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  // Loads and validates `dir`/hierarchy.tsh whole and opens every pack,
  // checking its size and header against the hierarchy. dataset.json is not
  // read. Messages read `<file>: byte <offset>: <reason>`.
  bool open(const std::string& dir, std::string& error);
  void close();

  const Hierarchy& hierarchy() const { return hierarchy_; }
  const std::string& dir() const { return dir_; }

  // Reads the stored bytes of one level (no decoding, no checksum).
  bool readLevel(std::uint32_t node, std::uint32_t level, std::vector<std::uint8_t>& raw, std::string& error) const;
  // readLevel + decodeLevel.
  bool loadLevel(std::uint32_t node, std::uint32_t level, NodeGeometry& out, std::string& error) const;

  // Checks the payload's length and XXH64 against the hierarchy, then decodes
  // it. Safe on any bytes. Messages name the pack file and byte offset.
  static bool decodeLevel(const Hierarchy& h, std::uint32_t node, std::uint32_t level, const std::uint8_t* data,
                          std::size_t size, NodeGeometry& out, std::string& error);
  // The same for a point dataset's levels (Hierarchy::isPoints()).
  bool loadPointLevel(std::uint32_t node, std::uint32_t level, NodePoints& out, std::string& error) const;
  static bool decodePointLevel(const Hierarchy& h, std::uint32_t node, std::uint32_t level, const std::uint8_t* data,
                               std::size_t size, NodePoints& out, std::string& error);

 private:
  std::string dir_;
  Hierarchy hierarchy_;
  std::vector<int> pack_fds_;
};

}  // namespace tessera::dataset
