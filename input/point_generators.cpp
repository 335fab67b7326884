// The built-in point clouds (point_generators.h). Every point is drawn from
// its own generator seeded by (seed, index), so the stream is the same
// whatever the batch sizes; directions use the plant's exact sine and
// cosine, and only the halo masses (once) and the log of the density (per
// point) call libm.
#include "input/point_generators.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "input/plant_builder.h"
#include "input/plant_generator.h"
#include "input/sources.h"

namespace tessera {

std::string PointReport::summary() const {
  std::string s = std::to_string(points) + " points";
  if (non_finite_dropped > 0)
    s += ", " + std::to_string(non_finite_dropped) + " with a NaN or infinite coordinate dropped";
  if (bad_radius > 0) s += ", " + std::to_string(bad_radius) + " unusable radii replaced by the default";
  return s;
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// A unit vector uniform on the sphere from two uniforms in [0, 1).
glm::dvec3 sphereDirection(double u, double v) {
  const double z = 1.0 - 2.0 * u;
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  double s = 0.0, c = 0.0;
  plant::sinCosTurns(v, s, c);
  return {r * c, r * s, z};
}

// A standard normal pair (Box-Muller with the exact sine and cosine; the log
// is libm's).
std::pair<double, double> normalPair(plant::Rng& rng) {
  const double u = 1.0 - rng.uniform();  // (0, 1]
  const double r = std::sqrt(-2.0 * std::log(u));
  double s = 0.0, c = 0.0;
  plant::sinCosTurns(rng.uniform(), s, c);
  return {r * c, r * s};
}

// Two unit vectors perpendicular to unit `d` and to each other.
void perpendiculars(const glm::dvec3& d, glm::dvec3& a, glm::dvec3& b) {
  const glm::dvec3 helper = std::abs(d.x) < 0.6 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  a = plant::unit(glm::cross(d, helper));
  b = glm::cross(d, a);
}

class ClusteredSource final : public PointSource {
 public:
  explicit ClusteredSource(const PointGeneratorOptions& o) : options_(o) {
    const double side = kClusteredBoxSide;
    plant::Rng rng(plant::mixSeed(o.seed, 0x6e6f646573ull));  // "nodes"
    std::vector<glm::dvec3> nodes(kNodes);
    for (glm::dvec3& n : nodes)
      n = glm::dvec3(rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9)) * side;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      std::vector<std::pair<double, std::size_t>> by_distance;
      for (std::size_t j = 0; j < nodes.size(); ++j) {
        if (j != i) by_distance.emplace_back(glm::length(nodes[j] - nodes[i]), j);
      }
      std::sort(by_distance.begin(), by_distance.end());
      for (std::size_t k = 0; k < 3; ++k) {
        const std::size_t j = by_distance[k].second;
        const std::pair<std::size_t, std::size_t> edge{std::min(i, j), std::max(i, j)};
        if (std::find(edge_ends_.begin(), edge_ends_.end(), edge) == edge_ends_.end()) edge_ends_.push_back(edge);
      }
    }
    double total_length = 0.0;
    for (const auto& [a, b] : edge_ends_) {
      Filament f{nodes[a], nodes[b] - nodes[a], 0.0, {}, {}};
      f.length = glm::length(f.axis);
      f.axis /= f.length;
      perpendiculars(f.axis, f.u, f.v);
      total_length += f.length;
      filaments_.push_back(f);
      filament_cdf_.push_back(total_length);
    }
    // Halos: a quarter on the nodes, the rest along the filaments; masses
    // dN/dm ~ m^-1.9 over four decades; Plummer scale ~ m^(1/3).
    const std::size_t halo_count = static_cast<std::size_t>(std::clamp<std::uint64_t>(o.points / 5000, 100, 40000));
    double total_mass = 0.0;
    for (std::size_t h = 0; h < halo_count; ++h) {
      Halo halo;
      if (rng.uniform() < 0.25) {
        halo.center = nodes[static_cast<std::size_t>(rng.below(static_cast<int>(nodes.size())))];
      } else {
        const Filament& f = filaments_[static_cast<std::size_t>(rng.below(static_cast<int>(filaments_.size())))];
        halo.center = f.start + f.axis * (rng.uniform() * f.length);
      }
      const auto [gx, gy] = normalPair(rng);
      const auto [gz, unused] = normalPair(rng);
      halo.center += glm::dvec3(gx, gy, gz) * (0.004 * side);
      const double k = 0.9, range = 1.0e4;
      const double mass = std::pow(1.0 - rng.uniform() * (1.0 - std::pow(range, -k)), -1.0 / k);  // 1 .. 1e4
      halo.scale = 0.002 * side * std::cbrt(mass);
      total_mass += mass;
      halo_cdf_.push_back(total_mass);
      halos_.push_back(halo);
    }
    const double n = static_cast<double>(o.points);
    for (std::size_t h = 0; h < halos_.size(); ++h) {
      const double mass = halo_cdf_[h] - (h > 0 ? halo_cdf_[h - 1] : 0.0);
      halos_[h].points = n * kHaloShare * mass / total_mass;
    }
    filament_points_per_m_ = n * kFilamentShare / total_length;
    background_density_ = n * (1.0 - kHaloShare - kFilamentShare) / (side * side * side);
  }

  bool next(PointBatch& out, std::size_t max_points) override {
    out.clear();
    const std::uint64_t end = std::min<std::uint64_t>(options_.points, done_ + std::max<std::size_t>(max_points, 1));
    for (; done_ < end; ++done_) {
      double density = 0.0;
      out.positions.push_back(point(done_, density));
      out.scalars.push_back(static_cast<float>(std::log10(density)));
      const double spacing = std::cbrt(1.0 / density);
      out.radii.push_back(
          static_cast<float>(std::clamp(0.5 * spacing, 1e-5 * kClusteredBoxSide, 0.01 * kClusteredBoxSide)));
    }
    report_.points = done_;
    return !out.positions.empty();
  }
  bool hasNormals() const override { return false; }
  bool hasColors() const override { return false; }
  bool hasRadii() const override { return true; }
  std::string scalarName() const override { return "log_density"; }
  std::uint64_t expectedPoints() const override { return options_.points; }
  std::uint64_t progressDone() const override { return done_; }
  const PointReport& report() const override { return report_; }
  std::string description() const override {
    return "points:clustered:" + std::to_string(options_.points) + ":" + std::to_string(options_.seed) +
           " (generated n-body-like points: " + std::to_string(halos_.size()) + " halos, " +
           std::to_string(filaments_.size()) + " filaments)";
  }
  bool surfaceSamples() const override { return false; }

 private:
  static constexpr std::size_t kNodes = 40;
  static constexpr double kHaloShare = 0.6, kFilamentShare = 0.3;
  struct Filament {
    glm::dvec3 start, axis;  // axis: unit
    double length;
    glm::dvec3 u, v;  // across it
  };
  struct Halo {
    glm::dvec3 center;
    double scale = 1.0;   // Plummer radius, metres
    double points = 0.0;  // expected points in it
  };

  static std::size_t pick(const std::vector<double>& cdf, double u) {
    const auto it = std::upper_bound(cdf.begin(), cdf.end(), u * cdf.back());
    return std::min<std::size_t>(static_cast<std::size_t>(it - cdf.begin()), cdf.size() - 1);
  }

  // Point `index` and the number density (points per cubic metre) of the
  // part it was drawn from, at it.
  glm::dvec3 point(std::uint64_t index, double& density) const {
    plant::Rng rng(plant::mixSeed(options_.seed, index + 1));
    const double which = rng.uniform();
    if (which < kHaloShare) {
      const Halo& h = halos_[pick(halo_cdf_, rng.uniform())];
      // Plummer: the mass inside r is (r^2 / (r^2 + a^2))^(3/2); cut at 99%.
      const double m = std::max(rng.uniform() * 0.99, 1e-12);
      const double m23 = std::cbrt(m * m);
      const double r = h.scale * std::sqrt(m23 / (1.0 - m23));
      const double q = 1.0 + (r * r) / (h.scale * h.scale);
      density = h.points * 3.0 / (4.0 * kPi * h.scale * h.scale * h.scale) / (q * q * std::sqrt(q));
      const double u = rng.uniform(), v = rng.uniform();
      return h.center + sphereDirection(u, v) * r;
    }
    if (which < kHaloShare + kFilamentShare) {
      const Filament& f = filaments_[pick(filament_cdf_, rng.uniform())];
      const double sigma = 0.006 * kClusteredBoxSide;
      const auto [a, b] = normalPair(rng);
      const double t = rng.uniform() * f.length;
      density = filament_points_per_m_ / (2.0 * kPi * sigma * sigma) * std::exp(-0.5 * (a * a + b * b));
      return f.start + f.axis * t + (f.u * a + f.v * b) * sigma;
    }
    density = background_density_;
    return glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * kClusteredBoxSide;
  }

  PointGeneratorOptions options_;
  std::vector<std::pair<std::size_t, std::size_t>> edge_ends_;
  std::vector<Filament> filaments_;
  std::vector<double> filament_cdf_;  // cumulative length
  std::vector<Halo> halos_;
  std::vector<double> halo_cdf_;  // cumulative mass
  double filament_points_per_m_ = 0.0, background_density_ = 0.0;
  std::uint64_t done_ = 0;
  PointReport report_;
};

double triangleArea(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  return 0.5 * glm::length(glm::cross(b - a, c - a));
}

// Stratified by area: point k lies at (k + jitter_k) / N of the way through
// the plant's total area, taken triangle after triangle in the generator's
// order, so the count is exact and the points follow the area.
class ScannedSource final : public PointSource {
 public:
  explicit ScannedSource(const PointGeneratorOptions& o) : options_(o) {
    plant_.target_triangles = std::clamp<std::uint64_t>(o.points / 20, 20000, 4000000);
    plant_.seed = o.seed;
    auto counting = plantSource(plant_);
    TriangleBatch batch;
    while (counting->next(batch, 65536)) {
      for (std::size_t t = 0; t < batch.triangleCount(); ++t) {
        total_area_ += triangleArea(batch.corners[3 * t], batch.corners[3 * t + 1], batch.corners[3 * t + 2]);
      }
    }
    triangles_ = plantSource(plant_);
    if (!triangles_->next(batch_, 65536)) throw InputError("points:scanned: the plant has no triangles");
    area_ = currentArea();
  }

  bool next(PointBatch& out, std::size_t max_points) override {
    out.clear();
    const std::size_t limit = std::max<std::size_t>(max_points, 1);
    const double n = static_cast<double>(options_.points);
    while (out.size() < limit && done_ < options_.points) {
      plant::Rng rng(plant::mixSeed(options_.seed, done_ + 1));
      const double at = (static_cast<double>(done_) + rng.uniform()) / n * total_area_;
      // Past the last triangle only by rounding: the point stays on it.
      while (at >= area_before_ + area_ && advance()) {
      }
      const glm::dvec3* c = &batch_.corners[3 * triangle_];
      const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
      const double w0 = 1.0 - r1, w1 = r1 * (1.0 - r2), w2 = r1 * r2;
      out.positions.push_back(c[0] * w0 + c[1] * w1 + c[2] * w2);
      const glm::vec3* nrm = &batch_.normals[3 * triangle_];
      const glm::dvec3 normal = glm::dvec3(nrm[0]) * w0 + glm::dvec3(nrm[1]) * w1 + glm::dvec3(nrm[2]) * w2;
      const double length = glm::length(normal);
      out.normals.push_back(length > 0.0 ? glm::vec3(normal / length) : glm::vec3(0.0f, 0.0f, 1.0f));
      out.colors.push_back(batch_.colors[3 * triangle_]);
      ++done_;
    }
    report_.points = done_;
    return !out.positions.empty();
  }
  bool hasNormals() const override { return true; }
  bool hasColors() const override { return true; }
  bool hasRadii() const override { return false; }
  std::string scalarName() const override { return {}; }
  std::uint64_t expectedPoints() const override { return options_.points; }
  std::uint64_t progressDone() const override { return done_; }
  const PointReport& report() const override { return report_; }
  std::string description() const override {
    return "points:scanned:" + std::to_string(options_.points) + ":" + std::to_string(options_.seed) +
           " (generated scan of the plant of " + std::to_string(plant_.target_triangles) + " triangles)";
  }
  bool surfaceSamples() const override { return true; }

 private:
  double currentArea() const {
    const glm::dvec3* c = &batch_.corners[3 * triangle_];
    return triangleArea(c[0], c[1], c[2]);
  }
  // On to the next triangle; false (staying on the last) when none is left.
  bool advance() {
    if (triangle_ + 1 < batch_.triangleCount()) {
      ++triangle_;
    } else {
      TriangleBatch next;
      if (!triangles_->next(next, 65536)) return false;
      batch_ = std::move(next);
      triangle_ = 0;
    }
    area_before_ += area_;
    area_ = currentArea();
    return true;
  }

  PointGeneratorOptions options_;
  PlantOptions plant_;
  double total_area_ = 0.0;
  std::unique_ptr<TriangleSource> triangles_;
  TriangleBatch batch_;
  std::size_t triangle_ = 0;
  double area_before_ = 0.0;  // of the triangles before batch_[triangle_], summed as total_area_ was
  double area_ = 0.0;         // of batch_[triangle_]
  std::uint64_t done_ = 0;
  PointReport report_;
};

bool parseCount(const std::string& text, std::uint64_t& out) {
  if (text.empty() || text.size() > 19 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  out = std::stoull(text);
  return out > 0;
}

}  // namespace

std::unique_ptr<PointSource> clusteredPointSource(const PointGeneratorOptions& options) {
  return std::make_unique<ClusteredSource>(options);
}

std::unique_ptr<PointSource> scannedPointSource(const PointGeneratorOptions& options) {
  return std::make_unique<ScannedSource>(options);
}

std::unique_ptr<PointSource> openPointGenerator(const std::string& spec) {
  if (spec.rfind("points:", 0) != 0) return nullptr;
  std::vector<std::string> parts;
  std::size_t start = 7;
  for (;;) {
    const std::size_t colon = spec.find(':', start);
    parts.push_back(spec.substr(start, colon == std::string::npos ? std::string::npos : colon - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  PointGeneratorOptions o;
  const bool kind_ok = !parts.empty() && (parts[0] == "clustered" || parts[0] == "scanned");
  const bool ok = kind_ok && (parts.size() == 2 || parts.size() == 3) && parseCount(parts[1], o.points) &&
                  (parts.size() == 2 || parseCount(parts[2], o.seed));
  if (!ok) {
    throw InputError(spec +
                     ": expected points:clustered:POINTS[:SEED] or points:scanned:POINTS[:SEED] with positive "
                     "integers, e.g. points:clustered:1000000:1");
  }
  return parts[0] == "clustered" ? clusteredPointSource(o) : scannedPointSource(o);
}

}  // namespace tessera
