// The on-disk dataset format, version 1: constants, the in-memory form of the
// hierarchy file, and its encoder and validating decoder. The byte layout of
// every field is in docs/dataset_format.md; tests/dataset pins it with stored
// bytes. A dataset is a directory:
//
//   hierarchy.tsh          the octree skeleton (this header's Hierarchy)
//   packs/pack_NNNN.tsp    node payloads, concatenated (payload_codec.h)
//   dataset.json           human-readable manifest; informative only
//
// Coordinates: boxes and origins are world metres in double precision;
// payload positions are stored relative to the node box and decoded relative
// to the node origin (invariant 7). Errors are object-space metres.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::dataset {

constexpr std::uint32_t kHierarchyMagic = 0x48445354u;  // bytes "TSDH"
constexpr std::uint32_t kTrailerMagic = 0x45445354u;    // bytes "TSDE"
constexpr std::uint32_t kPackMagic = 0x50445354u;       // bytes "TSDP"
constexpr std::uint16_t kFormatVersion = 1;

constexpr std::size_t kHeaderBytes = 80;
constexpr std::size_t kLevelRecordBytes = 36;
constexpr std::size_t kMaxLevels = 8;                                           // level 0 is the finest
constexpr std::size_t kNodeRecordBytes = 120 + kMaxLevels * kLevelRecordBytes;  // 408
constexpr std::size_t kTrailerBytes = 12;  // u64 XXH64 of all bytes before it, "TSDE"
constexpr std::size_t kPackHeaderBytes = 64;
constexpr std::size_t kVisibilitySamples = 20;
constexpr std::size_t kMaxChildren = 8;

// Sanity limits a reader enforces before it allocates anything.
constexpr std::uint32_t kMaxNodes = 1u << 21;  // 856 MB of node records
constexpr std::uint32_t kMaxPacks = 65535;     // pack index is a u16
constexpr std::uint32_t kMaxLevelVertices = 1u << 24;
constexpr std::uint32_t kMaxLevelTriangles = 1u << 25;

constexpr std::uint32_t kNoParent = 0xffffffffu;

// Header flags: which vertex attributes every payload of the dataset carries,
// and whether its payloads are points (point_payload.h) instead of triangles.
constexpr std::uint16_t kHasNormals = 1u << 0;
constexpr std::uint16_t kHasColors = 1u << 1;
constexpr std::uint16_t kPoints = 1u << 2;
constexpr std::uint16_t kHasScalars = 1u << 3;  // points only: one scalar per point
constexpr std::uint16_t kScattered = 1u << 4;   // points only: scattered data (blended), not samples of surfaces
constexpr std::uint16_t kKnownHeaderFlags = kHasNormals | kHasColors | kPoints | kHasScalars | kScattered;
// A point dataset's header is followed by this block: f32 scalar_min,
// f32 scalar_max (both 0 without scalars), 8 zero bytes.
constexpr std::size_t kPointBlockBytes = 16;

// Where one level of detail of one node lives and what it holds.
struct LevelRecord {
  std::uint32_t triangle_count = 0;
  std::uint32_t vertex_count = 0;
  std::uint16_t pack = 0;      // pack file index: packs/pack_NNNN.tsp
  std::uint64_t offset = 0;    // byte offset of the payload in that pack
  std::uint32_t length = 0;    // payload bytes
  float error_m = 0.0f;        // geometric error against the finest input, object-space metres
  std::uint64_t checksum = 0;  // XXH64 (seed 0) of the payload bytes
};

struct NodeRecord {
  Box3 box;                // conservative bounds of every level and of the children, world metres
  glm::dvec3 origin{0.0};  // decoded positions are relative to this, world metres
  std::uint32_t parent = kNoParent;
  std::uint32_t first_child = 0;  // children are nodes [first_child, first_child + child_count)
  std::uint8_t child_count = 0;
  std::uint8_t depth = 0;        // root 0
  std::uint8_t level_count = 0;  // 0: a node without geometry of its own
  // Coverage ratio of the node's geometry to its box, 0..255 = 0..1, seen
  // from sampleDirections()[k] (iWalk ch. 3.2).
  std::array<std::uint8_t, kVisibilitySamples> visibility{};
  // Normal cone: every front face of the node has a normal n with
  // dot(n, cone_axis) >= cone_cos. cone_cos = -1: no culling (cone_axis ignored).
  glm::vec3 cone_axis{0.0f, 0.0f, 1.0f};
  float cone_cos = -1.0f;
  std::array<LevelRecord, kMaxLevels> levels{};
};

// The decoded hierarchy file, held whole in memory by every server.
// Node 0 is the root; nodes are in breadth-first order, so a child's index is
// always greater than its parent's.
struct Hierarchy {
  std::uint16_t version = kFormatVersion;
  std::uint16_t flags = 0;                     // kHasNormals | kHasColors
  Box3 bounds;                                 // equals the root's box
  std::uint64_t total_triangles = 0;           // sum of level-0 triangles (points, in a point dataset) over leaves
  float scalar_min = 0.0f, scalar_max = 0.0f;  // points with scalars: the range over the finest levels
  std::vector<std::uint64_t> pack_bytes;       // exact size of each pack file
  std::vector<NodeRecord> nodes;
  // Not stored: the path the hierarchy was read from, used in messages.
  std::string source;

  bool hasNormals() const { return (flags & kHasNormals) != 0; }
  bool hasColors() const { return (flags & kHasColors) != 0; }
  bool isPoints() const { return (flags & kPoints) != 0; }
  bool hasScalars() const { return (flags & kHasScalars) != 0; }
  bool scattered() const { return (flags & kScattered) != 0; }
};

// The 20 sample directions of the visibility coefficients: the vertices of a
// regular dodecahedron, unit length, in this fixed order: the 8 cube corners
// (+-1, +-1, +-1) with x slowest and "-" before "+", then (0, +-1/phi, +-phi),
// (+-1/phi, +-phi, 0), (+-phi, 0, +-1/phi), each with the first signed
// component slowest, all divided by sqrt(3). Directions point from the node
// centre towards the viewpoint.
const std::array<glm::vec3, kVisibilitySamples>& sampleDirections();

// Index of the sample direction closest to `direction` (any length > 0).
std::size_t nearestSampleDirection(const glm::vec3& direction);

// Bytes of the hierarchy file for `h`, trailer included. Does not validate:
// tests use it to build hostile files.
std::vector<std::uint8_t> encodeHierarchy(const Hierarchy& h);

// Decodes and validates a whole hierarchy file (every byte untrusted): size,
// magic, version, trailer checksum, then validateHierarchy(). `name` is the
// file's path, used in messages, which read
// `<name>: byte <offset>: [node N [level L]: ]<reason>`.
bool decodeHierarchy(const std::uint8_t* data, std::size_t size, const std::string& name, Hierarchy& out,
                     std::string& error);

// Structural checks of a decoded hierarchy (also run by the writer before it
// publishes a dataset): a tree in breadth-first order, finite boxes with child
// boxes inside their parent's, level counts and byte ranges in bounds,
// monotonic errors (finer level <= coarser; a node's finest error >= the
// finest of each descendant under its nearest ancestor with geometry),
// consistent totals. Offsets in messages are where the
// field sits in the file.
bool validateHierarchy(const Hierarchy& h, const std::string& name, std::string& error);

// The box a view of the dataset should frame (the fitted view, the orbit,
// the depth range): `bounds` for triangles; for points the union of the
// leaves' boxes, since the root's box holds its coarse levels' splats too,
// each as wide as the cluster it stands for (a scanned shell's root box is
// 2.5 times its points' extent). A leaf's box is within its coarsest
// splats' extent of its points.
Box3 viewBounds(const Hierarchy& h);

// Bytes before the pack sizes: the header, and a point dataset's block.
std::size_t headerBytes(std::uint16_t flags);
// Byte offset of node `node`'s record in the hierarchy file (of a triangle
// dataset without `flags`).
std::uint64_t nodeRecordOffset(std::size_t pack_count, std::uint64_t node, std::uint16_t flags = 0);

// "packs/pack_0007.tsp"
std::string packFileName(std::uint32_t pack);

// XXH64, seed 0: the checksum of payloads and of the hierarchy file.
std::uint64_t checksum64(const void* data, std::size_t size);

}  // namespace tessera::dataset
