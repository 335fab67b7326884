// Spatial chunking of a triangle mesh: recursive median split of triangle
// centroids along the longest axis of their bounds (the "equal counts" BVH
// split: Pharr, Jakob, Humphreys, Physically Based Rendering, 3rd ed., 4.3.1).
// Cost: O(T log(T/N)) time with std::nth_element, 16 B per triangle and 4 B
// per vertex of scratch memory besides the chunks.
#include "render/chunker.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace tessera {
namespace {

constexpr std::uint32_t kUnmapped = std::numeric_limits<std::uint32_t>::max();

class Splitter {
 public:
  Splitter(const Mesh& mesh, std::uint32_t max_triangles, std::vector<MeshChunk>& out)
      : mesh_(mesh), max_triangles_(max_triangles), out_(out) {}

  void run() {
    const std::size_t triangle_count = mesh_.triangleCount();
    assert(triangle_count <= std::numeric_limits<std::uint32_t>::max());
    // Centroids as float offsets from the mesh's box centre: compact keys that
    // nth_element moves in place (cache-friendly), precise to ~1e-7 of the
    // mesh size; closer centroids only become ties, which the index breaks.
    const glm::dvec3 center = bounds(mesh_).center();
    keys_.resize(triangle_count);
    for (std::size_t t = 0; t < triangle_count; ++t) {
      const std::uint32_t* tri = &mesh_.indices[3 * t];
      assert(tri[0] < mesh_.vertexCount() && tri[1] < mesh_.vertexCount() && tri[2] < mesh_.vertexCount());
      const glm::dvec3 c = (mesh_.positions[tri[0]] + mesh_.positions[tri[1]] + mesh_.positions[tri[2]]) / 3.0 - center;
      Key& key = keys_[t];
      for (int a = 0; a < 3; ++a) {
        // A non-finite key would break the strict weak order nth_element needs.
        key.centroid[a] = std::isfinite(c[a]) ? static_cast<float>(c[a]) : 0.0f;
      }
      key.triangle = static_cast<std::uint32_t>(t);
    }
    remap_.assign(mesh_.vertexCount(), kUnmapped);
    if (triangle_count > 0) split(0, triangle_count);
  }

 private:
  struct Key {
    float centroid[3];
    std::uint32_t triangle;
  };

  void split(std::size_t begin, std::size_t end) {
    const std::size_t count = end - begin;
    if (count <= max_triangles_) {
      emitChunk(begin, end);
      return;
    }
    float lo[3] = {keys_[begin].centroid[0], keys_[begin].centroid[1], keys_[begin].centroid[2]};
    float hi[3] = {lo[0], lo[1], lo[2]};
    for (std::size_t i = begin + 1; i < end; ++i) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], keys_[i].centroid[a]);
        hi[a] = std::max(hi[a], keys_[i].centroid[a]);
      }
    }
    int axis = 0;
    if (hi[1] - lo[1] > hi[axis] - lo[axis]) axis = 1;
    if (hi[2] - lo[2] > hi[axis] - lo[axis]) axis = 2;
    // Ties on the coordinate are broken by triangle index: a strict total
    // order, so the two halves (as sets) do not depend on the library.
    const auto less = [axis](const Key& a, const Key& b) {
      return a.centroid[axis] < b.centroid[axis] || (a.centroid[axis] == b.centroid[axis] && a.triangle < b.triangle);
    };
    const std::size_t mid = begin + count / 2;
    std::nth_element(keys_.begin() + static_cast<std::ptrdiff_t>(begin),
                     keys_.begin() + static_cast<std::ptrdiff_t>(mid), keys_.begin() + static_cast<std::ptrdiff_t>(end),
                     less);
    split(begin, mid);
    split(mid, end);
  }

  void emitChunk(std::size_t begin, std::size_t end) {
    MeshChunk chunk;
    chunk.source_triangles.reserve(end - begin);
    for (std::size_t i = begin; i < end; ++i) chunk.source_triangles.push_back(keys_[i].triangle);
    std::sort(chunk.source_triangles.begin(), chunk.source_triangles.end());
    chunk.indices.reserve(chunk.source_triangles.size() * 3);
    for (const std::uint32_t t : chunk.source_triangles) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = mesh_.indices[3 * static_cast<std::size_t>(t) + k];
        if (remap_[v] == kUnmapped) {
          remap_[v] = static_cast<std::uint32_t>(chunk.source_vertices.size());
          chunk.source_vertices.push_back(v);
          chunk.bounds.extend(mesh_.positions[v]);
        }
        chunk.indices.push_back(remap_[v]);
      }
    }
    chunk.origin = chunk.bounds.center();
    chunk.offsets.reserve(chunk.source_vertices.size());
    for (const std::uint32_t v : chunk.source_vertices) {
      chunk.offsets.push_back(glm::vec3(mesh_.positions[v] - chunk.origin));
      remap_[v] = kUnmapped;
    }
    out_.push_back(std::move(chunk));
  }

  const Mesh& mesh_;
  const std::uint32_t max_triangles_;
  std::vector<MeshChunk>& out_;
  std::vector<Key> keys_;             // one per triangle, permuted by the splits
  std::vector<std::uint32_t> remap_;  // mesh vertex -> local index in the chunk being built
};

}  // namespace

std::vector<MeshChunk> splitIntoChunks(const Mesh& mesh, std::uint32_t max_triangles) {
  assert(max_triangles >= 1);
  std::vector<MeshChunk> chunks;
  Splitter(mesh, max_triangles, chunks).run();
  return chunks;
}

}  // namespace tessera
