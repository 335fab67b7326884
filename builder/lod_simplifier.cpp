// Node levels of detail by edge collapse with quadric error (meshoptimizer
// 0.18, after Garland & Heckbert 1997) and hierarchical LOD of inner nodes
// (Guthe et al., 001 sec. 4.1: coarse versions of the subtree, errors
// accumulated so they never decrease upwards). Cost: O(n log n) per level.
#include "builder/lod_simplifier.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <new>
#include <optional>
#include <utility>

#include <meshoptimizer.h>
#include <glm/geometric.hpp>

#include "common/radix_sort.h"

namespace tessera::builder {

namespace {

// A block starts with a header that records its capacity; the caller gets
// the bytes after it (16-byte aligned, as from malloc).
std::atomic<std::size_t> cache_limit_bytes{0};

struct alignas(16) BlockHeader {
  std::size_t capacity;
};

class ScratchCache {
 public:
  ~ScratchCache() {
    for (BlockHeader* b : free_) std::free(b);
  }

  void* allocate(std::size_t bytes) {
    // The smallest free block that fits; blocks much larger than asked for
    // stay for a later, larger request.
    std::size_t best = free_.size();
    for (std::size_t i = 0; i < free_.size(); ++i) {
      const std::size_t c = free_[i]->capacity;
      if (c >= bytes && c / 4 <= bytes && (best == free_.size() || c < free_[best]->capacity)) best = i;
    }
    BlockHeader* b = nullptr;
    if (best < free_.size()) {
      b = free_[best];
      cached_bytes_ -= b->capacity;
      free_[best] = free_.back();
      free_.pop_back();
    } else {
      b = static_cast<BlockHeader*>(std::malloc(sizeof(BlockHeader) + bytes));
      if (!b) throw std::bad_alloc();  // as meshopt's default (operator new)
      b->capacity = bytes;
    }
    return b + 1;
  }

  void release(void* p) {
    if (!p) return;
    BlockHeader* b = static_cast<BlockHeader*>(p) - 1;
    const std::size_t limit = cache_limit_bytes.load(std::memory_order_relaxed);
    if (b->capacity > limit) {
      std::free(b);
      return;
    }
    // Over the limit: the oldest blocks go first.
    while (!free_.empty() && cached_bytes_ + b->capacity > limit) {
      cached_bytes_ -= free_.front()->capacity;
      std::free(free_.front());
      free_.erase(free_.begin());
    }
    free_.push_back(b);
    cached_bytes_ += b->capacity;
  }

 private:
  std::vector<BlockHeader*> free_;
  std::size_t cached_bytes_ = 0;
};

thread_local ScratchCache scratch_cache;

void* cachedAllocate(std::size_t bytes) { return scratch_cache.allocate(bytes); }
void cachedRelease(void* p) { scratch_cache.release(p); }

}  // namespace

void useMeshoptScratchCache(std::size_t bytes_per_thread) {
  cache_limit_bytes.store(bytes_per_thread, std::memory_order_relaxed);
  static std::once_flag once;
  std::call_once(once, [] { meshopt_setAllocator(cachedAllocate, cachedRelease); });
}

void weldVertices(Mesh& soup) {
  const std::size_t n = soup.positions.size();
  if (n == 0) return;
  std::vector<meshopt_Stream> streams{{soup.positions.data(), sizeof(glm::dvec3), sizeof(glm::dvec3)}};
  if (soup.hasNormals()) streams.push_back({soup.normals.data(), sizeof(glm::vec3), sizeof(glm::vec3)});
  if (soup.hasColors()) streams.push_back({soup.colors.data(), sizeof(Rgba8), sizeof(Rgba8)});
  std::vector<unsigned int> remap(n);
  const std::size_t unique = meshopt_generateVertexRemapMulti(remap.data(), soup.indices.data(), soup.indices.size(), n,
                                                              streams.data(), streams.size());
  Mesh out;
  out.positions.resize(unique);
  meshopt_remapVertexBuffer(out.positions.data(), soup.positions.data(), n, sizeof(glm::dvec3), remap.data());
  if (soup.hasNormals()) {
    out.normals.resize(unique);
    meshopt_remapVertexBuffer(out.normals.data(), soup.normals.data(), n, sizeof(glm::vec3), remap.data());
  }
  if (soup.hasColors()) {
    out.colors.resize(unique);
    meshopt_remapVertexBuffer(out.colors.data(), soup.colors.data(), n, sizeof(Rgba8), remap.data());
  }
  out.indices.resize(soup.indices.size());
  meshopt_remapIndexBuffer(out.indices.data(), soup.indices.data(), soup.indices.size(), remap.data());
  soup = std::move(out);
}

void compactVertices(Mesh& mesh) {
  constexpr std::uint32_t kUnused = 0xffffffffu;
  std::vector<std::uint32_t> remap(mesh.positions.size(), kUnused);
  Mesh out;
  out.indices.reserve(mesh.indices.size());
  for (std::uint32_t v : mesh.indices) {
    if (remap[v] == kUnused) {
      remap[v] = static_cast<std::uint32_t>(out.positions.size());
      out.positions.push_back(mesh.positions[v]);
      if (mesh.hasNormals()) out.normals.push_back(mesh.normals[v]);
      if (mesh.hasColors()) out.colors.push_back(mesh.colors[v]);
    }
    out.indices.push_back(remap[v]);
  }
  mesh = std::move(out);
}

std::vector<std::uint32_t> distinctTriangles(const std::vector<std::uint32_t>& indices) {
  // Each triangle rotated so its smallest index comes first (winding kept),
  // then sorted: equal triangles meet. Indices under 2^21 (every leaf and
  // gathering the builder makes) sort as one key each, the three indices
  // in `bits` bits apiece (as many as the largest needs), whose order is the
  // triangles' lexicographic order: the same result as sorting the index
  // triples, by a radix sort over 3 * bits bits.
  constexpr int kMaxKeyBits = 21;
  const auto rotated = [](std::uint32_t a, std::uint32_t b, std::uint32_t c, auto&& emit) {
    if (a == b || b == c || a == c) return;
    while (a > b || a > c) {
      const std::uint32_t first = a;
      a = b, b = c, c = first;
    }
    emit(a, b, c);
  };
  const std::uint32_t largest = indices.empty() ? 0 : *std::max_element(indices.begin(), indices.end());
  std::vector<std::uint32_t> out;
  if (largest < (1u << kMaxKeyBits)) {
    const int bits = bitsFor(largest);
    std::vector<std::uint64_t> keys;
    keys.reserve(indices.size() / 3);
    for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
      rotated(indices[t], indices[t + 1], indices[t + 2], [&](std::uint64_t a, std::uint64_t b, std::uint64_t c) {
        keys.push_back(a << (2 * bits) | b << bits | c);
      });
    }
    std::vector<std::uint64_t> scratch;
    radixSort(keys, 3 * bits, scratch);
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    out.resize(3 * keys.size());
    const std::uint64_t mask = (std::uint64_t{1} << bits) - 1;
    for (std::size_t t = 0; t < keys.size(); ++t) {
      out[3 * t] = static_cast<std::uint32_t>(keys[t] >> (2 * bits));
      out[3 * t + 1] = static_cast<std::uint32_t>(keys[t] >> bits & mask);
      out[3 * t + 2] = static_cast<std::uint32_t>(keys[t] & mask);
    }
    return out;
  }
  std::vector<std::array<std::uint32_t, 3>> tris;
  tris.reserve(indices.size() / 3);
  for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
    rotated(indices[t], indices[t + 1], indices[t + 2], [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      tris.push_back({a, b, c});
    });
  }
  std::sort(tris.begin(), tris.end());
  tris.erase(std::unique(tris.begin(), tris.end()), tris.end());
  out.reserve(3 * tris.size());
  for (const auto& t : tris) out.insert(out.end(), t.begin(), t.end());
  return out;
}

std::vector<std::uint32_t> firstAtPosition(const Mesh& mesh) {
  // meshopt numbers the distinct positions in order of first use.
  const std::size_t n = mesh.positions.size();
  std::vector<std::uint32_t> position(n), first(n);
  const std::size_t distinct =
      meshopt_generateVertexRemap(position.data(), nullptr, n, mesh.positions.data(), n, sizeof(glm::dvec3));
  std::vector<std::uint32_t> first_of(distinct);
  for (std::uint32_t v = n; v-- > 0;) first_of[position[v]] = v;
  for (std::uint32_t v = 0; v < n; ++v) first[v] = first_of[position[v]];
  return first;
}

namespace {

// The lock triangles (v, v, v) of every vertex on a cut of `region` (see
// kLockCuts): a vertex of an open border by position (an edge that one
// triangle uses, wedges of one position counting as one vertex) within
// kCutBand times the longest edge of its triangles of the region's outside.
// A triangle of another cell that shares the vertex has its centroid
// outside the region, within two thirds of its own longest edge of the
// vertex: three times covers neighbours up to four and a half times the
// size of the triangles here (slivers beside larger triangles, as marching
// cubes makes them). meshopt 0.18 locks a vertex that has a self edge (its
// classification treats one as two open edges) and drops such triangles
// from its output: the vertices stay where they are, and the lock
// triangles leave no trace.
constexpr double kCutBand = 3.0;

std::vector<std::uint32_t> cutLocks(const Mesh& mesh, const std::vector<std::uint32_t>& triangles, const Box3& region) {
  const std::size_t n = mesh.positions.size();
  const std::vector<std::uint32_t> position = firstAtPosition(mesh);
  const int bits = bitsFor(n);
  std::vector<std::uint64_t> edges, scratch;
  edges.reserve(triangles.size());
  std::vector<double> longest2(n, 0.0);  // squared, by position
  for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
    double triangle2 = 0.0;  // the triangle's longest edge
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t va = triangles[t + k], vb = triangles[t + (k + 1) % 3];
      const std::uint64_t a = position[va], b = position[vb];
      edges.push_back(std::min(a, b) << bits | std::max(a, b));
      const glm::dvec3 d = mesh.positions[va] - mesh.positions[vb];
      triangle2 = std::max(triangle2, glm::dot(d, d));
    }
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = position[triangles[t + k]];
      longest2[p] = std::max(longest2[p], triangle2);
    }
  }
  radixSort(edges, 2 * bits, scratch);
  std::vector<std::uint8_t> locked(n, 0);
  const std::uint64_t mask = (std::uint64_t{1} << bits) - 1;
  const auto on_cut = [&](std::uint64_t p) {
    const glm::dvec3& at = mesh.positions[p];
    const glm::dvec3 inside = glm::min(at - region.min, region.max - at);  // negative outside
    const double nearest = std::min({inside.x, inside.y, inside.z});
    return nearest <= 0.0 || nearest * nearest <= kCutBand * kCutBand * longest2[p];
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i + 1;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1) {
      const std::uint64_t a = edges[i] >> bits, b = edges[i] & mask;
      if (!locked[a] && on_cut(a)) locked[a] = 1;
      if (!locked[b] && on_cut(b)) locked[b] = 1;
    }
    i = j;
  }
  std::vector<std::uint32_t> locks;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (locked[position[v]]) locks.insert(locks.end(), {v, v, v});
  }
  return locks;
}

// A mesh handed to meshopt one or more times: positions as floats relative
// to its box centre (a model far from the origin keeps its precision),
// meshopt's scale of them, distinctTriangles() of its indices, and, given
// the node's cell, those triangles followed by the lock triangles of its
// cuts (kLockCuts).
struct PreparedMesh {
  const Mesh* mesh = nullptr;
  std::vector<float> xyz;
  float scale = 0.f;
  std::vector<std::uint32_t> triangles;
  std::vector<std::uint32_t> with_cut_locks;

  PreparedMesh(const Mesh& in, const Box3* region) : PreparedMesh(in) {
    if (!region) return;
    with_cut_locks = triangles;
    const std::vector<std::uint32_t> locks = cutLocks(in, triangles, *region);
    with_cut_locks.insert(with_cut_locks.end(), locks.begin(), locks.end());
  }
  explicit PreparedMesh(const Mesh& in) : mesh(&in), xyz(3 * in.positions.size()) {
    const glm::dvec3 centre = bounds(in).center();
    for (std::size_t v = 0; v < in.positions.size(); ++v) {
      const glm::dvec3 p = in.positions[v] - centre;
      xyz[3 * v] = static_cast<float>(p.x), xyz[3 * v + 1] = static_cast<float>(p.y),
              xyz[3 * v + 2] = static_cast<float>(p.z);
    }
    scale = meshopt_simplifyScale(xyz.data(), in.positions.size(), 12);
    triangles = distinctTriangles(in.indices);
  }
};

// `out` = the vertices of `in` that `indices` use, in first-use order, and
// the indices renumbered to them (compactVertices() without copying `in`).
void compactInto(const Mesh& in, const std::uint32_t* indices, std::size_t count, Mesh& out) {
  constexpr std::uint32_t kUnused = 0xffffffffu;
  std::vector<std::uint32_t> remap(in.positions.size(), kUnused);
  std::vector<std::uint32_t> order;  // new vertex -> old vertex
  order.reserve(std::min(count, in.positions.size()));
  out.indices.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t v = indices[i];
    if (remap[v] == kUnused) {
      remap[v] = static_cast<std::uint32_t>(order.size());
      order.push_back(v);
    }
    out.indices[i] = remap[v];
  }
  out.positions.resize(order.size());
  for (std::size_t n = 0; n < order.size(); ++n) out.positions[n] = in.positions[order[n]];
  out.normals.clear();
  out.colors.clear();
  if (in.hasNormals()) {
    out.normals.resize(order.size());
    for (std::size_t n = 0; n < order.size(); ++n) out.normals[n] = in.normals[order[n]];
  }
  if (in.hasColors()) {
    out.colors.resize(order.size());
    for (std::size_t n = 0; n < order.size(); ++n) out.colors[n] = in.colors[order[n]];
  }
}

float simplifyPrepared(const PreparedMesh& in, std::size_t target_triangles, SimplifyMode mode, Mesh& out,
                       float max_relative_error) {
  const std::vector<std::uint32_t>& src = in.triangles;
  const std::size_t vertex_count = in.mesh->positions.size();
  float relative_error = 0.f;
  if (src.size() <= 3 * target_triangles) {  // the copies alone were over the target
    compactInto(*in.mesh, src.data(), src.size(), out);
    return 0.f;
  }
  std::vector<unsigned int> dst(src.size());
  std::size_t count = 0;
  if (mode == SimplifyMode::kSloppy) {
    count = meshopt_simplifySloppy(dst.data(), src.data(), src.size(), in.xyz.data(), vertex_count, 12,
                                   3 * target_triangles, max_relative_error, &relative_error);
  } else if (mode == SimplifyMode::kLockCuts) {
    assert(!in.with_cut_locks.empty() || src.empty() || in.mesh->positions.empty());
    const std::vector<std::uint32_t>& locked = in.with_cut_locks;
    dst.resize(locked.size());
    count = meshopt_simplify(dst.data(), locked.data(), locked.size(), in.xyz.data(), vertex_count, 12,
                             3 * target_triangles, max_relative_error, 0, &relative_error);
    // A call that stops before its first pass returns the lock triangles too.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < count; i += 3) {
      if (dst[i] == dst[i + 1]) continue;
      for (int k = 0; k < 3; ++k) dst[kept + k] = dst[i + k];
      kept += 3;
    }
    count = kept;
  } else {
    count = meshopt_simplify(dst.data(), src.data(), src.size(), in.xyz.data(), vertex_count, 12, 3 * target_triangles,
                             max_relative_error, 0, &relative_error);
  }
  compactInto(*in.mesh, dst.data(), count, out);
  return relative_error * in.scale;
}

}  // namespace

constexpr float kFirstLevelRelativeError = 1.0f / 128.0f;  // a gathering's first cap
constexpr float kFirstChainRelativeError = 1.0f / 512.0f;  // a chain's

LodChainOptions edgeCollapseChain() {
  LodChainOptions o;
  o.ratio = 0.5;
  o.min_progress = 0.8;
  return o;
}

void buildLodChain(std::vector<LodLevel>& levels, const LodChainOptions& options, const Box3& region) {
  assert(!levels.empty());
  std::optional<PreparedMesh> prepared;  // levels.back(), once for every cap tried on it
  for (float cap = kFirstChainRelativeError; cap < 1.0f && levels.size() < options.max_levels; cap *= 2.0f) {
    const std::size_t have = levels.back().mesh.triangleCount();
    const auto target = static_cast<std::size_t>(static_cast<double>(have) * options.ratio);
    if (target < options.min_triangles) break;
    if (!prepared) prepared.emplace(levels.back().mesh, &region);
    LodLevel next;
    const float step_m = simplifyPrepared(*prepared, target, SimplifyMode::kLockCuts, next.mesh, cap);
    const std::size_t got = next.mesh.triangleCount();
    if (got == 0 || static_cast<double>(got) > options.min_progress * static_cast<double>(have)) continue;
    next.error_m = levels.back().error_m + step_m;
    prepared.reset();
    levels.push_back(std::move(next));
  }
}

LodLevel simplifyGathered(const std::vector<const LodLevel*>& children, std::size_t target_triangles,
                          const Box3& region) {
  assert(!children.empty());
  Mesh soup;
  float child_error_m = 0.f;
  const bool normals = children.front()->mesh.hasNormals(), colors = children.front()->mesh.hasColors();
  // The children's indexed meshes one after the other: welding them gives
  // the same mesh as welding the soup of their corners (meshopt numbers the
  // unique vertices in the order the indices first use them, and every
  // child's vertex is used), with a third of the vertices to hash.
  std::size_t vertices = 0, corners = 0;
  for (const LodLevel* c : children) vertices += c->mesh.positions.size(), corners += c->mesh.indices.size();
  soup.positions.reserve(vertices);
  if (normals) soup.normals.reserve(vertices);
  if (colors) soup.colors.reserve(vertices);
  soup.indices.reserve(corners);
  for (const LodLevel* c : children) {
    child_error_m = std::max(child_error_m, c->error_m);
    const auto base = static_cast<std::uint32_t>(soup.positions.size());
    for (std::uint32_t v : c->mesh.indices) soup.indices.push_back(base + v);
    soup.positions.insert(soup.positions.end(), c->mesh.positions.begin(), c->mesh.positions.end());
    if (normals) soup.normals.insert(soup.normals.end(), c->mesh.normals.begin(), c->mesh.normals.end());
    if (colors) soup.colors.insert(soup.colors.end(), c->mesh.colors.begin(), c->mesh.colors.end());
  }
  weldVertices(soup);  // children's locked borders meet again here
  LodLevel out;
  out.error_m = child_error_m;
  if (soup.triangleCount() <= target_triangles) {
    out.mesh = std::move(soup);
    return out;
  }
  const PreparedMesh prepared(soup, &region);
  const auto near_target = [&](const Mesh& m) {
    return m.triangleCount() > 0 && m.triangleCount() <= 2 * target_triangles;
  };
  float step_m = 0.f;
  const glm::dvec3 size = bounds(soup).size();
  const double extent = std::max({size.x, size.y, size.z});  // what meshopt_simplifyScale measures
  float first_cap = kFirstLevelRelativeError;
  if (extent > 0.0) first_cap = std::max(first_cap, static_cast<float>(2.0 * child_error_m / extent));
  // One mode under caps growing eightfold from the first until a result is
  // within twice the target. When the first cap's result, carried on
  // without a cap (a pass over a fraction of the gathering), stays over
  // twice the target too, the parts and borders stop the collapse, not the
  // cap, and the larger caps (each another pass over the whole gathering)
  // would not get there either: the mode gives up.
  const auto under_caps = [&](SimplifyMode mode) {
    for (float cap = first_cap; cap < 1.0f; cap *= 8.0f) {
      Mesh result;
      const float e = simplifyPrepared(prepared, target_triangles, mode, result, cap);
      if (near_target(result)) {
        out.mesh = std::move(result);
        step_m = e;
        return true;
      }
      if (cap != first_cap || cap * 8.0f >= 1.0f || result.triangleCount() == 0) continue;
      Mesh unbounded;
      simplifyPrepared(PreparedMesh(result, mode == SimplifyMode::kLockCuts ? &region : nullptr), target_triangles,
                       mode, unbounded, 1.0f);
      if (!near_target(unbounded)) return false;
    }
    return false;
  };
  // Cuts locked first: the gathering's cuts are the children's, which kept
  // their finest vertices there, so a node simplified so meets its
  // neighbours at any level without cracks. A locked vertex stays, with a
  // triangle or two of its own mostly: with more of them than four times the
  // target no such result gets within twice it, and locking is not tried.
  // Then borders free (the seams may open), and kSloppy without a cap as the
  // last resort.
  const std::size_t locked = (prepared.with_cut_locks.size() - prepared.triangles.size()) / 3;
  const bool lockable = locked <= 4 * target_triangles;
  const bool done = (lockable && under_caps(SimplifyMode::kLockCuts)) || under_caps(SimplifyMode::kFree);
  if (!done) {
    Mesh candidate;
    const float e = simplifyPrepared(prepared, target_triangles, SimplifyMode::kSloppy, candidate, 1.0f);
    if (candidate.triangleCount() > 0) out.mesh = std::move(candidate), step_m = e;
  }
  if (out.mesh.triangleCount() == 0) out.mesh = std::move(soup);  // nothing simplified: keep the gathered mesh
  out.error_m = child_error_m + step_m;
  return out;
}

}  // namespace tessera::builder
