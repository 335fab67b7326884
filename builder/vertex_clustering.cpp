// Vertex clustering (Rossignac & Borrel, as used by iWalk, 000 ch. 3.3): one
// representative per occupied grid cell at the area-weighted average of its
// vertices (a vertex weighs the largest area of its incident faces), triangles
// collapsed to fewer than three cells dropped. A hash table over the cell
// coordinates keeps every step O(vertices + triangles).
#include "builder/vertex_clustering.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

namespace tessera::builder {
namespace {

constexpr std::int64_t kMaxCell = (std::int64_t{1} << 21) - 1;  // 21 bits per axis in a 64-bit key
constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};
constexpr std::uint32_t kUnused = 0xffffffffu;

std::int64_t cellCoordinate(double offset_m, double inv_cell) {
  const double q = std::floor(offset_m * inv_cell);
  if (!(q > 0.0)) return 0;  // also NaN
  return q >= static_cast<double>(kMaxCell) ? kMaxCell : static_cast<std::int64_t>(q);
}

// A float no smaller than `d`, so that stored bounds stay bounds.
float roundUp(double d) {
  float f = static_cast<float>(d);
  if (static_cast<double>(f) < d) f = std::nextafter(f, 1e30f);
  return f;
}

}  // namespace

float clusterOnce(const Mesh& in, const std::vector<float>& in_error_m, const Box3& box, double cell_m, Mesh& out,
                  std::vector<float>& out_error_m) {
  assert(&in != &out && in_error_m.size() == in.positions.size() && cell_m > 0.0);
  out = Mesh{};
  out_error_m.clear();
  const std::size_t nv = in.positions.size(), nt = in.triangleCount();
  if (nv == 0 || nt == 0) return 0.f;
  const bool normals = in.hasNormals(), colors = in.hasColors();
  const glm::dvec3 extent = box.size();
  cell_m = std::max(cell_m,
                    std::max({extent.x, extent.y, extent.z}) / static_cast<double>(kMaxCell));  // the key's resolution

  // Weights: the largest incident face area; a floor keeps a cell of only
  // degenerate faces' vertices defined (their plain average).
  std::vector<double> weight(nv, 1e-200);
  for (std::size_t t = 0; t < nt; ++t) {
    const double area = triangleArea(in, t);
    for (int k = 0; k < 3; ++k) {
      double& w = weight[in.indices[3 * t + k]];
      w = std::max(w, area);
    }
  }

  // Cells: open addressing on the packed cell coordinates.
  std::size_t capacity = 16;
  while (capacity < 2 * nv) capacity *= 2;
  int shift = 64;
  for (std::size_t c = capacity; c > 1; c >>= 1) --shift;
  std::vector<std::uint64_t> keys(capacity, kEmptyKey);
  std::vector<std::uint32_t> slot_cell(capacity);
  std::vector<std::uint32_t> cell_of(nv);
  std::vector<glm::dvec3> sum_p;
  std::vector<double> sum_w;
  std::vector<glm::dvec3> sum_n;
  std::vector<glm::dvec4> sum_c;
  std::vector<std::uint32_t> first_vertex;
  sum_p.reserve(nv / 2 + 1), sum_w.reserve(nv / 2 + 1), first_vertex.reserve(nv / 2 + 1);
  const double inv = 1.0 / cell_m;
  for (std::size_t v = 0; v < nv; ++v) {
    const glm::dvec3 d = in.positions[v] - box.min;
    const auto key = static_cast<std::uint64_t>(cellCoordinate(d.x, inv)) |
                     (static_cast<std::uint64_t>(cellCoordinate(d.y, inv)) << 21) |
                     (static_cast<std::uint64_t>(cellCoordinate(d.z, inv)) << 42);
    std::size_t slot = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift);
    while (keys[slot] != kEmptyKey && keys[slot] != key) slot = (slot + 1) & (capacity - 1);
    std::uint32_t c;
    if (keys[slot] == kEmptyKey) {
      keys[slot] = key;
      c = slot_cell[slot] = static_cast<std::uint32_t>(sum_w.size());
      sum_p.emplace_back(0.0), sum_w.push_back(0.0), first_vertex.push_back(static_cast<std::uint32_t>(v));
      if (normals) sum_n.emplace_back(0.0);
      if (colors) sum_c.emplace_back(0.0);
    } else {
      c = slot_cell[slot];
    }
    cell_of[v] = c;
    const double w = weight[v];
    sum_p[c] += w * in.positions[v];
    sum_w[c] += w;
    if (normals) sum_n[c] += w * glm::dvec3(in.normals[v]);
    if (colors) {
      const Rgba8 k = in.colors[v];
      sum_c[c] += w * glm::dvec4(k.r, k.g, k.b, k.a);
    }
  }
  keys = {}, slot_cell = {}, weight = {};
  const std::size_t nc = sum_w.size();
  std::vector<glm::dvec3> rep(nc);
  for (std::size_t c = 0; c < nc; ++c) rep[c] = sum_p[c] / sum_w[c];
  std::vector<double> cell_error(nc, 0.0);
  for (std::size_t v = 0; v < nv; ++v) {
    const std::uint32_t c = cell_of[v];
    cell_error[c] = std::max(cell_error[c], static_cast<double>(in_error_m[v]) + glm::length(in.positions[v] - rep[c]));
  }

  // Triangles over three distinct cells survive; cells get output indices by
  // first use.
  std::vector<std::uint32_t> out_index(nc, kUnused);
  out.indices.reserve(in.indices.size() / 2);
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t a = cell_of[in.indices[3 * t]], b = cell_of[in.indices[3 * t + 1]],
                        c = cell_of[in.indices[3 * t + 2]];
    if (a == b || b == c || a == c) continue;
    for (std::uint32_t cell : {a, b, c}) {
      if (out_index[cell] == kUnused) {
        out_index[cell] = static_cast<std::uint32_t>(out.positions.size());
        out.positions.push_back(rep[cell]);
        out_error_m.push_back(roundUp(cell_error[cell]));
        if (normals) {
          const double len = glm::length(sum_n[cell]);
          out.normals.push_back(len > 1e-30 ? glm::vec3(sum_n[cell] / len) : in.normals[first_vertex[cell]]);
        }
        if (colors) {
          const glm::dvec4 k = sum_c[cell] / sum_w[cell];
          const auto channel = [](double x) { return static_cast<std::uint8_t>(std::clamp(std::lround(x), 0l, 255l)); };
          out.colors.push_back(Rgba8{channel(k.x), channel(k.y), channel(k.z), channel(k.w)});
        }
      }
      out.indices.push_back(out_index[cell]);
    }
  }
  float largest = 0.f;
  for (float e : out_error_m) largest = std::max(largest, e);
  return largest;
}

float clusterTowards(const Mesh& in, const std::vector<float>& in_error_m, const Box3& box,
                     std::size_t target_triangles, double& cell_m, Mesh& out, std::vector<float>& out_error_m) {
  const double target = static_cast<double>(std::max<std::size_t>(target_triangles, 1));
  const glm::dvec3 extent = box.size();
  const double largest = std::max({extent.x, extent.y, extent.z, 1e-30});
  const double finest_m = largest / static_cast<double>(kMaxCell);  // the key's resolution
  double s = cell_m;
  if (!(s > 0.0) || !std::isfinite(s)) {
    // A surface of area A crosses about 1.5 A / s^2 cubes of side s, and a
    // closed surface has about twice as many triangles as vertices.
    const double area = surfaceArea(in);
    s = std::sqrt(1.5 * area / std::max(1.0, 0.5 * target));
    if (!(s > 0.0) || !std::isfinite(s)) s = largest / std::max(1.0, std::cbrt(0.5 * target));
  }
  Mesh candidate;
  std::vector<float> candidate_error;
  double best_score = 1e300, best_s = s;
  float best_error = 0.f;
  for (int attempt = 0; attempt < 4; ++attempt) {
    s = std::max(s, finest_m);
    const float e = clusterOnce(in, in_error_m, box, s, candidate, candidate_error);
    const double got = static_cast<double>(candidate.triangleCount());
    const double score = std::abs(std::log((got + 1.0) / (target + 1.0)));
    if (score < best_score) {
      best_score = score, best_s = s, best_error = e;
      std::swap(out, candidate);
      std::swap(out_error_m, candidate_error);
    }
    if (got >= 0.5 * target && got <= 1.5 * target) break;
    // Triangles fall about as the square of the cell size grows.
    s *= std::clamp(std::sqrt((got + 1.0) / (target + 1.0)), 0.25, 4.0);
  }
  cell_m = best_s;
  return best_error;
}

void buildClusterChain(std::vector<LodLevel>& levels, std::vector<float> last_error_m, const Box3& box,
                       const LodChainOptions& options) {
  assert(!levels.empty());
  double cell_m = 0.0;
  while (levels.size() < options.max_levels) {
    const std::size_t have = levels.back().mesh.triangleCount();
    const auto target = static_cast<std::size_t>(static_cast<double>(have) * options.ratio);
    if (target < options.min_triangles) break;
    LodLevel next;
    std::vector<float> next_error;
    double cell = cell_m > 0.0 ? 2.0 * cell_m : 0.0;  // nested in the previous grid
    const float e = clusterTowards(levels.back().mesh, last_error_m, box, target, cell, next.mesh, next_error);
    const std::size_t got = next.mesh.triangleCount();
    if (got == 0 || static_cast<double>(got) > options.min_progress * static_cast<double>(have)) break;
    next.error_m = std::max(e, levels.back().error_m);
    cell_m = cell;
    levels.push_back(std::move(next));
    last_error_m = std::move(next_error);
  }
}

std::vector<LodLevel> clusterGathered(const std::vector<const LodLevel*>& children, const Box3& box,
                                      std::size_t target_triangles, const LodChainOptions& options) {
  assert(!children.empty());
  Mesh soup;
  std::vector<float> soup_error;
  float child_error_m = 0.f;
  const bool normals = children.front()->mesh.hasNormals(), colors = children.front()->mesh.hasColors();
  for (const LodLevel* c : children) {
    child_error_m = std::max(child_error_m, c->error_m);
    const auto base = static_cast<std::uint32_t>(soup.positions.size());
    soup.positions.insert(soup.positions.end(), c->mesh.positions.begin(), c->mesh.positions.end());
    if (normals) soup.normals.insert(soup.normals.end(), c->mesh.normals.begin(), c->mesh.normals.end());
    if (colors) soup.colors.insert(soup.colors.end(), c->mesh.colors.begin(), c->mesh.colors.end());
    for (std::uint32_t i : c->mesh.indices) soup.indices.push_back(base + i);
    soup_error.insert(soup_error.end(), c->mesh.positions.size(), c->error_m);
  }
  std::vector<LodLevel> levels(1);
  std::vector<float> first_error;
  if (soup.triangleCount() > target_triangles) {
    double cell_m = 0.0;
    const float e = clusterTowards(soup, soup_error, box, target_triangles, cell_m, levels[0].mesh, first_error);
    levels[0].error_m = std::max(e, child_error_m);
  }
  if (levels[0].mesh.triangleCount() == 0) {
    // Small enough already (or nothing survived): the children as they are,
    // their shared border vertices welded.
    weldVertices(soup);
    levels[0].mesh = std::move(soup);
    levels[0].error_m = child_error_m;
    first_error.assign(levels[0].mesh.positions.size(), child_error_m);
  }
  buildClusterChain(levels, std::move(first_error), box, options);
  return levels;
}

}  // namespace tessera::builder
