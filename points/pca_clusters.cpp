// PCA-split clustering and cluster representatives (pca_clusters.h).
#include "points/pca_clusters.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <queue>
#include <utility>

#include <glm/geometric.hpp>

namespace tessera::points {

namespace {

// Sums over a cluster's points of d = x - origin: plain and size-weighted
// first moments and the plain second moments (xx, xy, xz, yy, yz, zz).
struct Moments {
  double n = 0.0, s = 0.0;
  glm::dvec3 sum{0.0}, weighted{0.0};
  double second[6] = {};

  void add(const glm::dvec3& d, double size) {
    n += 1.0;
    s += size;
    sum += d;
    weighted += d * size;
    second[0] += d.x * d.x;
    second[1] += d.x * d.y;
    second[2] += d.x * d.z;
    second[3] += d.y * d.y;
    second[4] += d.y * d.z;
    second[5] += d.z * d.z;
  }
  // The size-weighted centroid relative to the origin (the mean when no
  // point has a size).
  glm::dvec3 centroid() const { return s > 0.0 ? weighted / s : sum / n; }
  // sum (d - c)(d - c)^T, row major.
  void covariance(const glm::dvec3& c, double a[9]) const {
    const double cc[6] = {c.x * c.x, c.x * c.y, c.x * c.z, c.y * c.y, c.y * c.z, c.z * c.z};
    const double cs[6] = {c.x * sum.x, c.x * sum.y, c.x * sum.z, c.y * sum.y, c.y * sum.z, c.z * sum.z};
    const double sc[6] = {sum.x * c.x, sum.x * c.y, sum.x * c.z, sum.y * c.y, sum.y * c.z, sum.z * c.z};
    double u[6];
    for (int k = 0; k < 6; ++k) u[k] = second[k] - cs[k] - sc[k] + n * cc[k];
    a[0] = u[0], a[1] = u[1], a[2] = u[2];
    a[3] = u[1], a[4] = u[3], a[5] = u[4];
    a[6] = u[2], a[7] = u[4], a[8] = u[5];
  }
  // sum |d - c|^2, the distortion.
  double distortion(const glm::dvec3& c) const {
    if (n <= 1.0) return 0.0;
    const double trace = second[0] + second[3] + second[5];
    return std::max(0.0, trace - 2.0 * glm::dot(c, sum) + n * glm::dot(c, c));
  }
};

struct Cluster {
  std::uint32_t begin = 0, end = 0;  // range of the index array
  glm::dvec3 origin{0.0};            // the moments are taken about it
  Moments moments;
};

glm::dvec3 multiply(const double a[9], const glm::dvec3& v) {
  return {a[0] * v.x + a[1] * v.y + a[2] * v.z, a[3] * v.x + a[4] * v.y + a[5] * v.z,
          a[6] * v.x + a[7] * v.y + a[8] * v.z};
}

}  // namespace

glm::dvec3 principalAxis(const double a[9]) {
  int k = 0;
  if (a[4] > a[0]) k = 1;
  if (a[8] > a[k * 4]) k = 2;
  glm::dvec3 v(a[k], a[3 + k], a[6 + k]);
  double length = glm::length(v);
  if (!(length > 0.0) || !std::isfinite(length)) return {1.0, 0.0, 0.0};
  v /= length;
  // A split needs the axis's direction to about a degree, not to the last
  // bit: squaring the matrix twice makes each step four power steps, and
  // the iteration stops once the direction moves less than 1e-4.
  double a2[9], a4[9];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a2[r * 3 + c] = a[r * 3] * a[c] + a[r * 3 + 1] * a[3 + c] + a[r * 3 + 2] * a[6 + c];
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      a4[r * 3 + c] = a2[r * 3] * a2[c] + a2[r * 3 + 1] * a2[3 + c] + a2[r * 3 + 2] * a2[6 + c];
  }
  for (int iteration = 0; iteration < 16; ++iteration) {
    glm::dvec3 next = multiply(a4, v);
    length = glm::length(next);
    if (!(length > 0.0) || !std::isfinite(length)) break;
    next /= length;
    const double change = glm::dot(next - v, next - v);
    v = next;
    if (change < 1e-8) break;
  }
  return v;
}

void appendRepresentative(const PointSet& in, const std::uint32_t* indices, std::size_t count, RadiusRule rule,
                          PointSet& out) {
  assert(count > 0);
  const glm::dvec3 origin = in.positions[indices[0]];
  double size_sum = 0.0;
  glm::dvec3 weighted(0.0), plain(0.0);
  std::size_t largest = indices[0];
  for (std::size_t k = 0; k < count; ++k) {
    const std::uint32_t i = indices[k];
    const glm::dvec3 d = in.positions[i] - origin;
    size_sum += in.radii[i];
    weighted += d * static_cast<double>(in.radii[i]);
    plain += d;
    if (in.radii[i] > in.radii[largest]) largest = i;
  }
  const glm::dvec3 center = origin + (size_sum > 0.0 ? weighted / size_sum : plain / static_cast<double>(count));

  double flux = 0.0, area = 0.0, spread = 0.0, extent = 0.0;
  glm::dvec3 normal(0.0), color(0.0);
  double alpha = 0.0, scalar = 0.0;
  for (std::size_t k = 0; k < count; ++k) {
    const std::uint32_t i = indices[k];
    const double s = in.radii[i];
    const double f = s * s * in.weights[i];
    const double distance = glm::length(in.positions[i] - center);
    flux += f;
    area += s * s;
    if (i != largest) spread += s * distance;
    extent = std::max(extent, distance + in.extents[i]);
    if (in.hasNormals()) normal += glm::dvec3(in.normals[i]) * f;
    if (in.hasColors()) {
      const Rgba8& c = in.colors[i];
      color += glm::dvec3(c.r, c.g, c.b) * f;
      alpha += c.a * f;
    }
    if (in.hasScalars()) scalar += in.scalars[i] * f;
  }
  const double s_m = in.radii[largest];
  double radius = s_m;
  if (count > 1) {
    radius = rule == RadiusRule::kScattered ? s_m + 0.5 * std::sqrt(spread / static_cast<double>(count - 1))
                                            : std::max(s_m, std::sqrt(area));
  }
  // Saturation (seed 003 sec. 4: the size grows where the intensity would
  // overflow): a weight past kMaxWeight widens the splat instead.
  if (radius > 0.0 && flux / (radius * radius) > kMaxWeight) radius = std::sqrt(flux / kMaxWeight);
  out.positions.push_back(center);
  out.radii.push_back(static_cast<float>(radius));
  out.weights.push_back(radius > 0.0 ? static_cast<float>(flux / (radius * radius)) : 0.0f);
  out.extents.push_back(static_cast<float>(extent));
  // Means weighted by flux; a cluster without flux (no size or no weight)
  // takes its points' plain means.
  const bool by_flux = flux > 0.0;
  auto mean = [&](auto field) {
    double total = 0.0;
    for (std::size_t k = 0; k < count; ++k) total += field(indices[k]);
    return total / static_cast<double>(count);
  };
  if (in.hasNormals()) {
    if (!by_flux) {
      for (std::size_t k = 0; k < count; ++k) normal += glm::dvec3(in.normals[indices[k]]);
    }
    const double length = glm::length(normal);
    out.normals.push_back(length > 1e-12 ? glm::vec3(normal / length) : glm::vec3(0.0f));
  }
  if (in.hasColors()) {
    glm::dvec3 rgb = by_flux ? color / flux : glm::dvec3(0.0);
    double a = by_flux ? alpha / flux : 0.0;
    if (!by_flux) {
      rgb = {mean([&](std::uint32_t i) { return in.colors[i].r; }),
             mean([&](std::uint32_t i) { return in.colors[i].g; }),
             mean([&](std::uint32_t i) { return in.colors[i].b; })};
      a = mean([&](std::uint32_t i) { return in.colors[i].a; });
    }
    auto channel = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0l, 255l)); };
    out.colors.push_back({channel(rgb.x), channel(rgb.y), channel(rgb.z), channel(a)});
  }
  if (in.hasScalars()) {
    out.scalars.push_back(
        static_cast<float>(by_flux ? scalar / flux : mean([&](std::uint32_t i) { return in.scalars[i]; })));
  }
}

PointSet clusterPoints(const PointSet& in, std::size_t target, RadiusRule rule, ClusterStats* stats,
                       std::vector<std::uint32_t>* cluster_of, std::size_t runs) {
  const std::size_t n = in.size();
  target = std::max<std::size_t>(target, 1);
  std::vector<std::uint32_t> index(n), scratch(n);
  for (std::size_t i = 0; i < n; ++i) index[i] = static_cast<std::uint32_t>(i);

  std::vector<Cluster> clusters;
  // (distortion, cluster): the largest first, ties to the lower index.
  std::priority_queue<std::pair<double, std::int64_t>> heap;
  auto push = [&](Cluster c) {
    const double d = c.moments.distortion(c.moments.centroid());
    clusters.push_back(std::move(c));
    if (d > 0.0) heap.emplace(d, -static_cast<std::int64_t>(clusters.size() - 1));
  };
  ClusterStats local;
  // The first clusters: the whole set, or runs of `runs` consecutive points
  // (spatially coherent input) when that leaves fewer clusters than the target.
  const std::size_t run = runs > 0 && n / runs < target ? runs : n;
  for (std::size_t begin = 0; begin < n; begin += run) {
    Cluster first;
    first.begin = static_cast<std::uint32_t>(begin);
    first.end = static_cast<std::uint32_t>(std::min(n, begin + run));
    first.origin = in.positions[begin];
    for (std::size_t i = first.begin; i < first.end; ++i)
      first.moments.add(in.positions[i] - first.origin, in.radii[i]);
    push(first);
  }
  while (clusters.size() < target && !heap.empty()) {
    const std::size_t c = static_cast<std::size_t>(-heap.top().second);
    heap.pop();
    const Cluster parent = clusters[c];
    const glm::dvec3 centroid = parent.moments.centroid();
    double a[9];
    parent.moments.covariance(centroid, a);
    const glm::dvec3 axis = principalAxis(a);
    const glm::dvec3 center = parent.origin + centroid;
    // One pass: each point to its side (front of scratch: >= 0, back: < 0),
    // both sides' moments about the parent's centroid.
    Moments front, back;
    std::uint32_t f = parent.begin, b = parent.end;
    for (std::uint32_t k = parent.begin; k < parent.end; ++k) {
      const std::uint32_t i = index[k];
      const glm::dvec3 d = in.positions[i] - center;
      if (glm::dot(d, axis) >= 0.0) {
        scratch[f++] = i;
        front.add(d, in.radii[i]);
      } else {
        scratch[--b] = i;
        back.add(d, in.radii[i]);
      }
    }
    if (f == parent.begin || f == parent.end) {
      // Every point on one side of the plane (a weighted centroid on the
      // hull of nearly coincident points): split at the median projection
      // instead, or not at all when the projections are all equal.
      std::copy(index.begin() + parent.begin, index.begin() + parent.end, scratch.begin() + parent.begin);
      auto by_projection = [&](std::uint32_t x, std::uint32_t y) {
        const double px = glm::dot(in.positions[x] - center, axis), py = glm::dot(in.positions[y] - center, axis);
        return px != py ? px > py : x < y;
      };
      const std::uint32_t middle = parent.begin + (parent.end - parent.begin) / 2;
      std::nth_element(scratch.begin() + parent.begin, scratch.begin() + middle, scratch.begin() + parent.end,
                       by_projection);
      const double lo = glm::dot(in.positions[scratch[middle]] - center, axis);
      double hi = lo;
      for (std::uint32_t k = parent.begin; k < middle; ++k) {
        hi = std::max(hi, glm::dot(in.positions[scratch[k]] - center, axis));
      }
      if (!(hi > lo)) {
        continue;
      }
      front = Moments{}, back = Moments{};
      for (std::uint32_t k = parent.begin; k < parent.end; ++k) {
        const std::uint32_t i = scratch[k];
        (k < middle ? front : back).add(in.positions[i] - center, in.radii[i]);
      }
      f = middle;
    }
    std::copy(scratch.begin() + parent.begin, scratch.begin() + parent.end, index.begin() + parent.begin);
    ++local.splits;
    clusters[c] = Cluster{parent.begin, f, center, front};
    const double d = front.distortion(front.centroid());
    if (d > 0.0) heap.emplace(d, -static_cast<std::int64_t>(c));
    push(Cluster{f, parent.end, center, back});
  }

  // Representatives in the order of the index array: clusters are its
  // ranges, found by their first entry (a pass in order, no sort).
  std::vector<std::uint32_t> cluster_at(n + 1, 0xffffffffu);
  for (std::size_t c = 0; c < clusters.size(); ++c) cluster_at[clusters[c].begin] = static_cast<std::uint32_t>(c);
  PointSet out;
  out.reserve(clusters.size(), in.hasNormals(), in.hasColors(), in.hasScalars());
  if (cluster_of) cluster_of->assign(n, 0);
  for (std::size_t begin = 0, k = 0; begin < n; ++k) {
    const Cluster& c = clusters[cluster_at[begin]];
    appendRepresentative(in, index.data() + c.begin, c.end - c.begin, rule, out);
    if (cluster_of) {
      for (std::uint32_t j = c.begin; j < c.end; ++j) (*cluster_of)[index[j]] = static_cast<std::uint32_t>(k);
    }
    begin = c.end;
  }
  local.clusters = clusters.size();
  if (clusters.size() < target) {
    // What is left with more than one point has no axis to split along.
    for (const Cluster& c : clusters) local.unsplittable += c.end - c.begin > 1;
  }
  if (stats) *stats = local;
  return out;
}

}  // namespace tessera::points
