// cells.tsc codec (octree_cells.h). Layout:
//   header 32 B: u32 "TSDC", u16 version, u16 flags (1 lod meshopt,
//                2 visibility, 4 zstd, 8 lod clustering), u32 node count, u32 max triangles per
//                leaf, u8 max cell depth, u8 normal bits, u8[14] zero
//   cells 40 B each, hierarchy order: f64[3] min, f64 size, u8 depth, u8[7] zero
//   trailer 12 B: u64 XXH64 of everything before it, u32 "TSDE"
#include "dataset/octree_cells.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "dataset/byte_io.h"

namespace tessera::dataset {
namespace {

constexpr std::uint16_t kCellLodMeshopt = 1u << 0;
constexpr std::uint16_t kCellVisibility = 1u << 1;
constexpr std::uint16_t kCellZstd = 1u << 2;
constexpr std::uint16_t kCellLodCluster = 1u << 3;
constexpr std::uint16_t kKnownCellFlags = kCellLodMeshopt | kCellVisibility | kCellZstd | kCellLodCluster;

std::string at(const std::string& name, std::uint64_t offset) {
  return name + ": byte " + std::to_string(offset) + ": ";
}

bool inside(const Box3& inner, const Box3& outer) {
  for (int a = 0; a < 3; ++a) {
    if (inner.min[a] < outer.min[a] || inner.max[a] > outer.max[a]) return false;
  }
  return true;
}

}  // namespace

std::vector<std::uint8_t> encodeOctreeCells(const OctreeCells& c) {
  std::vector<std::uint8_t> out;
  detail::ByteWriter w(out);
  const CellBuildParameters& p = c.parameters;
  const std::uint16_t flags =
      static_cast<std::uint16_t>((p.lod_meshopt ? kCellLodMeshopt : 0) | (p.visibility ? kCellVisibility : 0) |
                                 (p.compress ? kCellZstd : 0) | (p.lod_cluster ? kCellLodCluster : 0));
  w.put(kCellsMagic), w.put(kCellsVersion), w.put(flags);
  w.put(static_cast<std::uint32_t>(c.cells.size()));
  w.put(p.max_triangles_per_leaf);
  w.put(p.max_cell_depth), w.put(p.normal_bits);
  w.putZeros(kCellsHeaderBytes - out.size());
  for (const OctreeCell& cell : c.cells) {
    w.put(cell.min.x), w.put(cell.min.y), w.put(cell.min.z), w.put(cell.size_m);
    w.put(cell.cell_depth);
    w.putZeros(7);
  }
  w.put(checksum64(out.data(), out.size()));
  w.put(kTrailerMagic);
  return out;
}

bool decodeOctreeCells(const std::uint8_t* p, std::size_t size, const std::string& name, const Hierarchy& h,
                       OctreeCells& out, std::string& error) {
  using detail::load;
  const std::size_t n = h.nodes.size();
  const std::size_t expected = kCellsHeaderBytes + n * kCellRecordBytes + kTrailerBytes;
  if (size < kCellsHeaderBytes) {
    error = at(name, size) + "file ends inside the " + std::to_string(kCellsHeaderBytes) + "-byte header (truncated?)";
    return false;
  }
  if (load<std::uint32_t>(p, 0) != kCellsMagic) {
    error = at(name, 0) + "bad magic: not a Tessera cells file (\"TSDC\")";
    return false;
  }
  if (load<std::uint16_t>(p, 4) != kCellsVersion) {
    error = at(name, 4) + "cells version " + std::to_string(load<std::uint16_t>(p, 4)) + ", this build reads version " +
            std::to_string(kCellsVersion) + " only";
    return false;
  }
  const std::uint16_t flags = load<std::uint16_t>(p, 6);
  if (flags & ~kKnownCellFlags) {
    error = at(name, 6) + "unknown flags (known: 1 lod meshopt, 2 visibility, 4 zstd, 8 lod cluster)";
    return false;
  }
  if ((flags & kCellLodMeshopt) && (flags & kCellLodCluster)) {
    error = at(name, 6) + "flags ask for levels by meshopt and by vertex clustering at once";
    return false;
  }
  if (load<std::uint32_t>(p, 8) != n) {
    error = at(name, 8) + std::to_string(load<std::uint32_t>(p, 8)) + " cells for a hierarchy of " + std::to_string(n) +
            " nodes (the file belongs to another dataset)";
    return false;
  }
  if (size != expected) {
    error = at(name, std::min(size, expected)) + "file is " + std::to_string(size) + " bytes, " + std::to_string(n) +
            " cells take " + std::to_string(expected);
    return false;
  }
  const std::size_t body = size - kTrailerBytes;
  if (load<std::uint32_t>(p, body + 8) != kTrailerMagic) {
    error = at(name, body + 8) + "bad trailer magic (truncated or not written to the end)";
    return false;
  }
  if (load<std::uint64_t>(p, body) != checksum64(p, body)) {
    error = at(name, body) + "checksum mismatch: the file is corrupt";
    return false;
  }
  OctreeCells c;
  c.parameters.lod_meshopt = (flags & kCellLodMeshopt) != 0;
  c.parameters.lod_cluster = (flags & kCellLodCluster) != 0;
  c.parameters.visibility = (flags & kCellVisibility) != 0;
  c.parameters.compress = (flags & kCellZstd) != 0;
  c.parameters.max_triangles_per_leaf = load<std::uint32_t>(p, 12);
  c.parameters.max_cell_depth = load<std::uint8_t>(p, 16);
  c.parameters.normal_bits = load<std::uint8_t>(p, 17);
  if (c.parameters.max_triangles_per_leaf < 1 || c.parameters.max_triangles_per_leaf > kMaxLevelTriangles) {
    error = at(name, 12) + "max triangles per leaf " + std::to_string(c.parameters.max_triangles_per_leaf) +
            " outside 1.." + std::to_string(kMaxLevelTriangles);
    return false;
  }
  if (c.parameters.max_cell_depth > kMaxCellDepth) {
    error = at(name, 16) + "max cell depth " + std::to_string(c.parameters.max_cell_depth) + " above " +
            std::to_string(kMaxCellDepth);
    return false;
  }
  if (c.parameters.normal_bits != 8 && c.parameters.normal_bits != 16) {
    error = at(name, 17) + "normal bits must be 8 or 16";
    return false;
  }
  for (std::size_t o = 18; o < kCellsHeaderBytes; ++o) {
    if (p[o] != 0) {
      error = at(name, o) + "reserved header byte is not zero";
      return false;
    }
  }
  c.cells.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t o = kCellsHeaderBytes + i * kCellRecordBytes;
    OctreeCell& cell = c.cells[i];
    cell.min = {load<double>(p, o), load<double>(p, o + 8), load<double>(p, o + 16)};
    cell.size_m = load<double>(p, o + 24);
    cell.cell_depth = load<std::uint8_t>(p, o + 32);
    const std::string where = at(name, o) + "cell of node " + std::to_string(i) + ": ";
    for (std::size_t r = 33; r < kCellRecordBytes; ++r) {
      if (p[o + r] != 0) {
        error = at(name, o + r) + "cell of node " + std::to_string(i) + ": reserved byte is not zero";
        return false;
      }
    }
    if (!std::isfinite(cell.min.x) || !std::isfinite(cell.min.y) || !std::isfinite(cell.min.z) ||
        !std::isfinite(cell.size_m) || !(cell.size_m > 0.0) || !std::isfinite(cell.min.x + cell.size_m) ||
        !std::isfinite(cell.min.y + cell.size_m) || !std::isfinite(cell.min.z + cell.size_m)) {
      error = where + "not a finite cube of positive size";
      return false;
    }
    const std::uint32_t parent = h.nodes[i].parent;
    if (parent != kNoParent) {
      const OctreeCell& pc = c.cells[parent];  // parent < i: breadth-first order, validated with the hierarchy
      if (!inside(cell.region(), pc.region()) || cell.cell_depth <= pc.cell_depth) {
        error = where + "not inside its parent's cell, or not deeper";
        return false;
      }
    }
  }
  out = std::move(c);
  return true;
}

bool readOctreeCells(const std::string& dir, const Hierarchy& h, OctreeCells& out, std::string& error) {
  const std::string name = dir + "/" + kCellsFileName;
  std::error_code ec;
  const std::uintmax_t file_bytes = std::filesystem::file_size(name, ec);
  const std::uintmax_t expected = kCellsHeaderBytes + h.nodes.size() * kCellRecordBytes + kTrailerBytes;
  if (!ec && file_bytes != expected) {
    error = at(name, 0) + "file is " + std::to_string(file_bytes) + " bytes, " + std::to_string(h.nodes.size()) +
            " cells take " + std::to_string(expected);
    return false;
  }
  std::ifstream in(name, std::ios::binary);
  if (!in) {
    error = name + ": cannot open (a dataset without it can be drawn but not grown with `tessera-build add`)";
    return false;
  }
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) {
    error = name + ": read error";
    return false;
  }
  return decodeOctreeCells(bytes.data(), bytes.size(), name, h, out, error);
}

}  // namespace tessera::dataset
