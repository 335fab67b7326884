// Encoding and validating decoding of the hierarchy file (dataset_format.h,
// docs/dataset_format.md). Explicit little-endian fields; the decoder checks
// the size implied by the header, the trailer checksum, then every field and
// the tree structure before the hierarchy is handed out. Cost: O(file bytes).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <xxhash.h>

#include "dataset/byte_io.h"
#include "dataset/dataset_format.h"

namespace tessera::dataset {
namespace {

using detail::ByteWriter;
using detail::load;

// Offsets inside a node record and a level record (docs/dataset_format.md).
constexpr std::size_t kNodeBoxMin = 0, kNodeBoxMax = 24, kNodeOrigin = 48, kNodeParent = 72, kNodeFirstChild = 76,
                      kNodeChildCount = 80, kNodeDepth = 81, kNodeLevelCount = 82, kNodeReserved = 83,
                      kNodeConeAxis = 84, kNodeConeCos = 96, kNodeVisibility = 100, kNodeLevels = 120;
constexpr std::size_t kLevelTriangles = 0, kLevelVertices = 4, kLevelPack = 8, kLevelReserved = 10, kLevelOffset = 12,
                      kLevelLength = 20, kLevelError = 24, kLevelChecksum = 28;
static_assert(kNodeLevels + kMaxLevels * kLevelRecordBytes == kNodeRecordBytes);
static_assert(kLevelChecksum + 8 == kLevelRecordBytes);

std::string at(const std::string& name, std::uint64_t offset) {
  return name + ": byte " + std::to_string(offset) + ": ";
}
std::string atNode(const std::string& name, std::uint64_t offset, std::size_t node) {
  return at(name, offset) + "node " + std::to_string(node) + ": ";
}
std::string atLevel(const std::string& name, std::uint64_t offset, std::size_t node, std::size_t level) {
  return at(name, offset) + "node " + std::to_string(node) + " level " + std::to_string(level) + ": ";
}

std::string hex(std::uint64_t v, int digits) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%0*llx", digits, static_cast<unsigned long long>(v));
  return buf;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void putVec(ByteWriter& w, const glm::dvec3& v) { w.put(v.x), w.put(v.y), w.put(v.z); }
glm::dvec3 loadVec(const std::uint8_t* p, std::size_t off) {
  return {load<double>(p, off), load<double>(p, off + 8), load<double>(p, off + 16)};
}

bool isZero(const LevelRecord& l) {
  return l.triangle_count == 0 && l.vertex_count == 0 && l.pack == 0 && l.offset == 0 && l.length == 0 &&
         std::bit_cast<std::uint32_t>(l.error_m) == 0 && l.checksum == 0;
}

float finestError(const NodeRecord& n) { return n.levels[0].error_m; }

}  // namespace

std::uint64_t checksum64(const void* data, std::size_t size) { return XXH64(data, size, 0); }

std::size_t headerBytes(std::uint16_t flags) { return kHeaderBytes + ((flags & kPoints) ? kPointBlockBytes : 0); }

std::uint64_t nodeRecordOffset(std::size_t pack_count, std::uint64_t node, std::uint16_t flags) {
  return headerBytes(flags) + 8ull * pack_count + node * kNodeRecordBytes;
}

std::string packFileName(std::uint32_t pack) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "packs/pack_%04u.tsp", pack);
  return buf;
}

std::vector<std::uint8_t> encodeHierarchy(const Hierarchy& h) {
  std::vector<std::uint8_t> out;
  out.reserve(nodeRecordOffset(h.pack_bytes.size(), h.nodes.size(), h.flags) + kTrailerBytes);
  ByteWriter w(out);
  w.put(kHierarchyMagic);
  w.put(h.version);
  w.put(h.flags);
  w.put(static_cast<std::uint32_t>(h.nodes.size()));
  w.put(static_cast<std::uint32_t>(h.pack_bytes.size()));
  w.put(static_cast<std::uint32_t>(kNodeRecordBytes));
  w.put(std::uint32_t{0});
  putVec(w, h.bounds.min);
  putVec(w, h.bounds.max);
  w.put(h.total_triangles);
  if (h.flags & kPoints) {
    w.put(h.scalar_min), w.put(h.scalar_max);
    w.putZeros(8);
  }
  for (std::uint64_t b : h.pack_bytes) w.put(b);
  for (const NodeRecord& n : h.nodes) {
    putVec(w, n.box.min);
    putVec(w, n.box.max);
    putVec(w, n.origin);
    w.put(n.parent), w.put(n.first_child);
    w.put(n.child_count), w.put(n.depth), w.put(n.level_count), w.put(std::uint8_t{0});
    w.put(n.cone_axis.x), w.put(n.cone_axis.y), w.put(n.cone_axis.z), w.put(n.cone_cos);
    w.putBytes(n.visibility.data(), n.visibility.size());
    for (const LevelRecord& l : n.levels) {
      w.put(l.triangle_count), w.put(l.vertex_count), w.put(l.pack), w.put(std::uint16_t{0});
      w.put(l.offset), w.put(l.length), w.put(l.error_m), w.put(l.checksum);
    }
  }
  w.put(checksum64(out.data(), out.size()));
  w.put(kTrailerMagic);
  return out;
}

bool decodeHierarchy(const std::uint8_t* p, std::size_t size, const std::string& name, Hierarchy& out,
                     std::string& error) {
  if (size < kHeaderBytes) {
    error = at(name, size) + "file ends inside the " + std::to_string(kHeaderBytes) + "-byte header (truncated?)";
    return false;
  }
  const std::uint32_t magic = load<std::uint32_t>(p, 0);
  if (magic != kHierarchyMagic) {
    error = at(name, 0) + "bad magic " + hex(magic, 8) + ", expected " + hex(kHierarchyMagic, 8) +
            " (\"TSDH\"): not a Tessera hierarchy file";
    return false;
  }
  const std::uint16_t version = load<std::uint16_t>(p, 4);
  if (version != kFormatVersion) {
    error = at(name, 4) + "format version " + std::to_string(version) + ", this build reads version " +
            std::to_string(kFormatVersion) + " only";
    return false;
  }
  const std::uint16_t flags = load<std::uint16_t>(p, 6);
  if (flags & ~kKnownHeaderFlags) {
    error = at(name, 6) + "unknown header flags " + hex(flags, 4) +
            " (known: 0x0001 normals, 0x0002 colours, 0x0004 points, 0x0008 scalars, 0x0010 scattered)";
    return false;
  }
  if ((flags & (kHasScalars | kScattered)) && !(flags & kPoints)) {
    error = at(name, 6) + "header flags " + hex(flags, 4) + ": scalars and scattered (0x0018) need points (0x0004)";
    return false;
  }
  const std::size_t header = headerBytes(flags);
  if (size < header) {
    error = at(name, size) + "file ends inside the " + std::to_string(header) + "-byte header of a point dataset";
    return false;
  }
  const std::uint32_t node_count = load<std::uint32_t>(p, 8);
  const std::uint32_t pack_count = load<std::uint32_t>(p, 12);
  const std::uint32_t record_bytes = load<std::uint32_t>(p, 16);
  if (record_bytes != kNodeRecordBytes) {
    error = at(name, 16) + "node record size " + std::to_string(record_bytes) + ", version 1 has " +
            std::to_string(kNodeRecordBytes);
    return false;
  }
  if (load<std::uint32_t>(p, 20) != 0) {
    error = at(name, 20) + "reserved field is not zero";
    return false;
  }
  if (node_count == 0 || node_count > kMaxNodes) {
    error = at(name, 8) + "node count " + std::to_string(node_count) + " outside 1.." + std::to_string(kMaxNodes);
    return false;
  }
  if (pack_count > kMaxPacks) {
    error = at(name, 12) + "pack count " + std::to_string(pack_count) + " exceeds " + std::to_string(kMaxPacks);
    return false;
  }
  const std::uint64_t expected = nodeRecordOffset(pack_count, node_count, flags) + kTrailerBytes;
  if (size != expected) {
    error = at(name, size < expected ? size : expected) + std::to_string(node_count) + " nodes and " +
            std::to_string(pack_count) + " packs need a file of " + std::to_string(expected) + " bytes, file has " +
            std::to_string(size) + (size < expected ? " (truncated, or the node count lies)" : " (trailing bytes)");
    return false;
  }
  const std::size_t trailer = size - kTrailerBytes;
  if (load<std::uint32_t>(p, trailer + 8) != kTrailerMagic) {
    error = at(name, trailer + 8) + "bad trailer magic, expected \"TSDE\" (truncated or overwritten?)";
    return false;
  }
  const std::uint64_t stored_sum = load<std::uint64_t>(p, trailer);
  const std::uint64_t actual_sum = checksum64(p, trailer);
  if (stored_sum != actual_sum) {
    error = at(name, trailer) + "checksum mismatch: trailer says " + hex(stored_sum, 16) + ", bytes 0.." +
            std::to_string(trailer) + " hash to " + hex(actual_sum, 16) + " (corrupt file)";
    return false;
  }

  Hierarchy h;
  h.version = version;
  h.flags = flags;
  h.source = name;
  h.bounds.min = loadVec(p, 24);
  h.bounds.max = loadVec(p, 48);
  h.total_triangles = load<std::uint64_t>(p, 72);
  if (flags & kPoints) {
    h.scalar_min = load<float>(p, kHeaderBytes);
    h.scalar_max = load<float>(p, kHeaderBytes + 4);
    if (load<std::uint64_t>(p, kHeaderBytes + 8) != 0) {
      error = at(name, kHeaderBytes + 8) + "reserved bytes of the point block are not zero";
      return false;
    }
  }
  h.pack_bytes.resize(pack_count);
  for (std::uint32_t i = 0; i < pack_count; ++i) h.pack_bytes[i] = load<std::uint64_t>(p, header + 8 * i);
  h.nodes.resize(node_count);
  for (std::uint32_t i = 0; i < node_count; ++i) {
    const std::uint64_t base = nodeRecordOffset(pack_count, i, flags);
    const std::uint8_t* r = p + base;
    NodeRecord& n = h.nodes[i];
    n.box.min = loadVec(r, kNodeBoxMin);
    n.box.max = loadVec(r, kNodeBoxMax);
    n.origin = loadVec(r, kNodeOrigin);
    n.parent = load<std::uint32_t>(r, kNodeParent);
    n.first_child = load<std::uint32_t>(r, kNodeFirstChild);
    n.child_count = r[kNodeChildCount];
    n.depth = r[kNodeDepth];
    n.level_count = r[kNodeLevelCount];
    if (r[kNodeReserved] != 0) {
      error = atNode(name, base + kNodeReserved, i) + "reserved byte is not zero";
      return false;
    }
    n.cone_axis = {load<float>(r, kNodeConeAxis), load<float>(r, kNodeConeAxis + 4), load<float>(r, kNodeConeAxis + 8)};
    n.cone_cos = load<float>(r, kNodeConeCos);
    std::memcpy(n.visibility.data(), r + kNodeVisibility, kVisibilitySamples);
    for (std::size_t l = 0; l < kMaxLevels; ++l) {
      const std::uint8_t* lr = r + kNodeLevels + l * kLevelRecordBytes;
      LevelRecord& level = n.levels[l];
      level.triangle_count = load<std::uint32_t>(lr, kLevelTriangles);
      level.vertex_count = load<std::uint32_t>(lr, kLevelVertices);
      level.pack = load<std::uint16_t>(lr, kLevelPack);
      if (load<std::uint16_t>(lr, kLevelReserved) != 0) {
        error = atLevel(name, base + kNodeLevels + l * kLevelRecordBytes + kLevelReserved, i, l) +
                "reserved field is not zero";
        return false;
      }
      level.offset = load<std::uint64_t>(lr, kLevelOffset);
      level.length = load<std::uint32_t>(lr, kLevelLength);
      level.error_m = load<float>(lr, kLevelError);
      level.checksum = load<std::uint64_t>(lr, kLevelChecksum);
    }
  }
  if (!validateHierarchy(h, name, error)) return false;
  out = std::move(h);
  return true;
}

Box3 viewBounds(const Hierarchy& h) {
  if (!h.isPoints()) return h.bounds;
  Box3 box;
  for (const NodeRecord& n : h.nodes) {
    if (n.child_count == 0 && n.level_count != 0) box.extend(n.box);
  }
  return box.empty() ? h.bounds : box;
}

bool validateHierarchy(const Hierarchy& h, const std::string& name, std::string& error) {
  const std::size_t packs = h.pack_bytes.size();
  const std::size_t count = h.nodes.size();
  if (count == 0 || count > kMaxNodes) {
    error = at(name, 8) + "node count " + std::to_string(count) + " outside 1.." + std::to_string(kMaxNodes);
    return false;
  }
  if (!finite(h.bounds.min) || !finite(h.bounds.max) || h.bounds.min.x > h.bounds.max.x ||
      h.bounds.min.y > h.bounds.max.y || h.bounds.min.z > h.bounds.max.z) {
    error = at(name, 24) + "dataset bounding box is not finite or has min > max";
    return false;
  }
  if (h.isPoints()) {
    const bool range_ok =
        h.hasScalars() ? std::isfinite(h.scalar_min) && std::isfinite(h.scalar_max) && h.scalar_min <= h.scalar_max
                       : h.scalar_min == 0.0f && h.scalar_max == 0.0f;
    if (!range_ok) {
      error = at(name, kHeaderBytes) + "scalar range " + fmt(h.scalar_min) + " .. " + fmt(h.scalar_max) +
              (h.hasScalars() ? " is not finite with min <= max" : " must be 0 .. 0 without scalars");
      return false;
    }
  }
  for (std::size_t k = 0; k < packs; ++k) {
    if (h.pack_bytes[k] < kPackHeaderBytes) {
      error = at(name, headerBytes(h.flags) + 8 * k) + "pack " + std::to_string(k) + " size " +
              std::to_string(h.pack_bytes[k]) + " is below its " + std::to_string(kPackHeaderBytes) + "-byte header";
      return false;
    }
  }
  std::uint64_t leaf_triangles = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const NodeRecord& n = h.nodes[i];
    const std::uint64_t base = nodeRecordOffset(packs, i, h.flags);
    if (!finite(n.box.min) || !finite(n.box.max)) {
      error = atNode(name, base + kNodeBoxMin, i) + "box is not finite";
      return false;
    }
    for (int a = 0; a < 3; ++a) {
      if (n.box.min[a] > n.box.max[a]) {
        error = atNode(name, base + kNodeBoxMin + 8 * a, i) + "box min " + fmt(n.box.min[a]) + " > max " +
                fmt(n.box.max[a]) + " on axis " + "xyz"[a];
        return false;
      }
    }
    if (!finite(n.origin)) {
      error = atNode(name, base + kNodeOrigin, i) + "origin is not finite";
      return false;
    }
    // Payload positions decode as floats relative to the origin: the box's
    // extent must be finite as a float, and the origin inside the box.
    {
      const glm::dvec3 extent = n.box.max - n.box.min;
      const double largest = std::max({extent.x, extent.y, extent.z});
      if (!(largest < static_cast<double>(std::numeric_limits<float>::max()))) {
        error =
            atNode(name, base + kNodeBoxMin, i) + "box extent " + fmt(largest) + " m is too large for float positions";
        return false;
      }
      const double tol = 1e-6 * largest + 1e-9;
      for (int a = 0; a < 3; ++a) {
        if (!(n.origin[a] >= n.box.min[a] - tol && n.origin[a] <= n.box.max[a] + tol)) {
          error = atNode(name, base + kNodeOrigin + 8 * a, i) + "origin " + fmt(n.origin[a]) + " on axis " + "xyz"[a] +
                  " is outside the box";
          return false;
        }
      }
    }
    // The tree: node 0 is the root; every other node's parent comes before it
    // and lists it in its contiguous child range. So each node has exactly one
    // parent, there are no cycles, and every node is reachable from the root.
    if (i == 0) {
      if (n.parent != kNoParent) {
        error = atNode(name, base + kNodeParent, i) + "the root's parent must be 0xffffffff, found " +
                std::to_string(n.parent);
        return false;
      }
      if (n.depth != 0) {
        error = atNode(name, base + kNodeDepth, i) + "the root's depth must be 0, found " + std::to_string(n.depth);
        return false;
      }
      if (n.box.min != h.bounds.min || n.box.max != h.bounds.max) {
        error = atNode(name, base + kNodeBoxMin, i) + "the root's box differs from the dataset bounding box";
        return false;
      }
    } else {
      if (n.parent >= i) {
        error = atNode(name, base + kNodeParent, i) + "parent " + std::to_string(n.parent) +
                " must come before the node (breadth-first order; a cycle or forward link)";
        return false;
      }
      const NodeRecord& p = h.nodes[n.parent];
      if (i < p.first_child || i >= std::uint64_t{p.first_child} + p.child_count) {
        error = atNode(name, base + kNodeParent, i) + "parent " + std::to_string(n.parent) +
                " does not list it among its children";
        return false;
      }
      if (n.depth != p.depth + 1) {
        error = atNode(name, base + kNodeDepth, i) + "depth " + std::to_string(n.depth) + ", parent's depth is " +
                std::to_string(p.depth);
        return false;
      }
      const glm::dvec3 extent = p.box.max - p.box.min;
      const double tol = 1e-6 * std::max({extent.x, extent.y, extent.z}) + 1e-9;
      for (int a = 0; a < 3; ++a) {
        if (n.box.min[a] < p.box.min[a] - tol || n.box.max[a] > p.box.max[a] + tol) {
          error = atNode(name, base + kNodeBoxMin + 8 * a, i) + "box [" + fmt(n.box.min[a]) + ", " + fmt(n.box.max[a]) +
                  "] on axis " + "xyz"[a] + " is outside parent " + std::to_string(n.parent) + "'s [" +
                  fmt(p.box.min[a]) + ", " + fmt(p.box.max[a]) + "]";
          return false;
        }
      }
    }
    if (n.child_count > kMaxChildren) {
      error = atNode(name, base + kNodeChildCount, i) + "child count " + std::to_string(n.child_count) + " exceeds " +
              std::to_string(kMaxChildren);
      return false;
    }
    if (n.child_count > 0) {
      if (n.first_child <= i || std::uint64_t{n.first_child} + n.child_count > count) {
        error = atNode(name, base + kNodeFirstChild, i) + "child range " + std::to_string(n.first_child) + ".." +
                std::to_string(std::uint64_t{n.first_child} + n.child_count) +
                " must lie after the node and inside the " + std::to_string(count) + " nodes";
        return false;
      }
      for (std::uint32_t c = n.first_child; c < n.first_child + n.child_count; ++c) {
        if (h.nodes[c].parent != i) {
          error = atNode(name, base + kNodeFirstChild, i) + "child " + std::to_string(c) + " names parent " +
                  std::to_string(h.nodes[c].parent) + " (child ranges overlap)";
          return false;
        }
      }
    } else if (n.first_child != 0) {
      error = atNode(name, base + kNodeFirstChild, i) + "a leaf's first child must be 0";
      return false;
    }
    if (!std::isfinite(n.cone_cos) || n.cone_cos < -1.0f || n.cone_cos > 1.0f || !std::isfinite(n.cone_axis.x) ||
        !std::isfinite(n.cone_axis.y) || !std::isfinite(n.cone_axis.z)) {
      error = atNode(name, base + kNodeConeAxis, i) + "normal cone must be finite with cos in [-1, 1]";
      return false;
    }
    if (n.cone_cos > -1.0f) {
      const float len =
          std::sqrt(n.cone_axis.x * n.cone_axis.x + n.cone_axis.y * n.cone_axis.y + n.cone_axis.z * n.cone_axis.z);
      if (std::abs(len - 1.0f) > 1e-3f) {
        error = atNode(name, base + kNodeConeAxis, i) + "normal cone axis has length " + fmt(len) + ", expected 1";
        return false;
      }
    }
    if (n.level_count > kMaxLevels) {
      error = atNode(name, base + kNodeLevelCount, i) + "level count " + std::to_string(n.level_count) + " exceeds " +
              std::to_string(kMaxLevels);
      return false;
    }
    for (std::size_t l = 0; l < kMaxLevels; ++l) {
      const LevelRecord& lv = n.levels[l];
      const std::uint64_t lbase = base + kNodeLevels + l * kLevelRecordBytes;
      if (l >= n.level_count) {
        if (!isZero(lv)) {
          error = atLevel(name, lbase, i, l) + "unused level slot is not zero";
          return false;
        }
        continue;
      }
      if (h.isPoints() ? lv.triangle_count != 0 : lv.triangle_count == 0 || lv.triangle_count > kMaxLevelTriangles) {
        error =
            atLevel(name, lbase + kLevelTriangles, i, l) + "triangle count " + std::to_string(lv.triangle_count) +
            (h.isPoints() ? " in a point dataset (must be 0)" : " outside 1.." + std::to_string(kMaxLevelTriangles));
        return false;
      }
      if (lv.vertex_count == 0 || lv.vertex_count > kMaxLevelVertices) {
        error = atLevel(name, lbase + kLevelVertices, i, l) + (h.isPoints() ? "point count " : "vertex count ") +
                std::to_string(lv.vertex_count) + " outside 1.." + std::to_string(kMaxLevelVertices);
        return false;
      }
      if (lv.pack >= packs) {
        error = atLevel(name, lbase + kLevelPack, i, l) + "pack " + std::to_string(lv.pack) + " but the dataset has " +
                std::to_string(packs) + " packs";
        return false;
      }
      const std::uint64_t pack_size = h.pack_bytes[lv.pack];
      if (lv.offset < kPackHeaderBytes || lv.offset > pack_size || lv.length > pack_size - lv.offset) {
        const std::string file = packFileName(lv.pack).substr(6);  // drop "packs/"
        const std::string range =
            std::to_string(lv.offset) + ".." + (lv.offset > pack_size ? "" : std::to_string(lv.offset + lv.length));
        error = atLevel(name, lbase + kLevelOffset, i, l) + "byte range " + range +
                (lv.offset < kPackHeaderBytes
                     ? " starts inside the " + std::to_string(kPackHeaderBytes) + "-byte header of " + file
                     : " exceeds " + file + " (" + std::to_string(pack_size) + " bytes)");
        return false;
      }
      if (lv.length == 0) {
        error = atLevel(name, lbase + kLevelLength, i, l) + "payload length is 0";
        return false;
      }
      if (!std::isfinite(lv.error_m) || lv.error_m < 0.0f) {
        error = atLevel(name, lbase + kLevelError, i, l) + "error " + fmt(lv.error_m) + " m is not finite and >= 0";
        return false;
      }
      if (l > 0 && lv.error_m < n.levels[l - 1].error_m) {
        error = atLevel(name, lbase + kLevelError, i, l) + "error " + fmt(lv.error_m) + " m is below the finer level " +
                std::to_string(l - 1) + "'s " + fmt(n.levels[l - 1].error_m) + " m (errors must not decrease)";
        return false;
      }
    }
    if (i > 0 && n.level_count > 0) {
      // A runtime refines a node whose finest level is too coarse for the
      // view, so a child's finest error must not exceed the nearest
      // geometry-holding ancestor's (checked child by child): refining never
      // makes the error larger.
      for (std::uint32_t up = n.parent; up != kNoParent; up = h.nodes[up].parent) {
        const NodeRecord& a = h.nodes[up];
        if (a.level_count == 0) continue;
        if (finestError(a) < finestError(n)) {
          error = atLevel(name, base + kNodeLevels + kLevelError, i, 0) + "finest error " + fmt(finestError(n)) +
                  " m exceeds ancestor " + std::to_string(up) + "'s " + fmt(finestError(a)) +
                  " m (errors must not grow towards the leaves)";
          return false;
        }
        break;  // the nearest ancestor with geometry; it was checked against its own in turn
      }
    }
    if (n.child_count == 0 && n.level_count > 0) {
      leaf_triangles += h.isPoints() ? n.levels[0].vertex_count : n.levels[0].triangle_count;
    }
  }
  if (leaf_triangles != h.total_triangles) {
    const char* what = h.isPoints() ? "points" : "triangles";
    error = at(name, 72) + "total " + what + " " + std::to_string(h.total_triangles) +
            ", the leaves' finest levels hold " + std::to_string(leaf_triangles);
    return false;
  }
  return true;
}

}  // namespace tessera::dataset
