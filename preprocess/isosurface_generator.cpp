// Isosurface benchmark generator: a warped gyroid (Schoen's G surface) cut by
// a ball, f(p) = gyroid(p) + noise(p) + shell(|p|) = 0, extracted by marching
// tetrahedra (six tetrahedra per cube around its main diagonal, so that
// neighbouring cubes split their shared faces alike and the surface has no
// cracks; see Treece, Prager and Gee, "Regularised marching tetrahedra",
// 1999). One pass over the grid, slab by slab: O(cells^3) field evaluations,
// two grid slices of memory; the resolution is solved from the target by
// counting on small grids (triangles grow as cells^2).
#include "preprocess/isosurface_generator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include <glm/geometric.hpp>

#include "preprocess/plant_builder.h"  // Rng, sinCosTurns

namespace tessera {

namespace {

using glm::dvec3;

constexpr double kHalf = 50.0;        // the grid spans [-kHalf, kHalf]^3
constexpr double kBall = 45.0;        // radius where the shell term takes over
constexpr double kShell = 3.0;        // shell term at kBall, beyond |gyroid + noise|
constexpr double kPeriod = 22.0;      // gyroid period, metres
constexpr int kWaves = 3;             // noise terms
constexpr int kSmallGrid = 48;        // first counting grid
constexpr int kMaxCountedGrid = 160;  // largest grid counted exactly

// The scalar field and its gradient; parameters drawn from the seed.
class Field {
 public:
  explicit Field(std::uint64_t seed) {
    plant::Rng rng(plant::mixSeed(seed, 0x150));
    for (int w = 0; w < kWaves; ++w) {
      // A direction, a wavelength (15..40 m), a phase and an amplitude.
      dvec3 d(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
      d = plant::unit(d + dvec3(0.0, 0.0, 1e-3));
      const double wavelength = rng.uniform(15.0, 40.0);
      waves_[w].k = d / wavelength;  // turns per metre
      waves_[w].phase = rng.uniform();
      waves_[w].amplitude = rng.uniform(0.15, 0.3);
    }
    offset_ = dvec3(rng.uniform(), rng.uniform(), rng.uniform());  // gyroid shift, turns
  }

  // f(p), and its gradient in `grad`: the same six sines give both.
  double value(const dvec3& p, glm::vec3& grad) const {
    double s[3], c[3];
    for (int a = 0; a < 3; ++a) plant::sinCosTurns(p[a] / kPeriod + offset_[a], s[a], c[a]);
    constexpr double kTurn = 6.283185307179586;
    const double k = kTurn / kPeriod;
    double f = s[0] * c[1] + s[1] * c[2] + s[2] * c[0];
    dvec3 g(k * (c[0] * c[1] - s[2] * s[0]), k * (c[1] * c[2] - s[0] * s[1]),
            k * (c[2] * c[0] - s[1] * s[2]));
    for (const Wave& w : waves_) {
      double sn = 0.0, cs = 0.0;
      plant::sinCosTurns(w.k.x * p.x + w.k.y * p.y + w.k.z * p.z + w.phase, sn, cs);
      f += w.amplitude * sn;
      g += (w.amplitude * cs * kTurn) * w.k;
    }
    const double r2 = (p.x * p.x + p.y * p.y + p.z * p.z) / (kBall * kBall);
    const double r6 = r2 * r2 * r2;
    g += (8.0 * kShell * r6 / (kBall * kBall)) * p;
    grad = glm::vec3(g);
    return f + kShell * r6 * r2 - 0.3;
  }

 private:
  struct Wave {
    dvec3 k;
    double phase = 0.0, amplitude = 0.0;
  };
  Wave waves_[kWaves];
  dvec3 offset_;
};

// The six tetrahedra of a cube around its diagonal 0-7 (corner bits: x 1,
// y 2, z 4), each as a path 0 -> one axis -> two axes -> 7.
constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                             {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

// Marches the grid of `cells`^3 over the box, slab by slab and row by row.
// With `out` null it only counts.
class Marcher {
 public:
  Marcher(const Field& field, int cells)
      : field_(field), n_(cells), h_(2.0 * kHalf / cells),
        lower_(static_cast<std::size_t>(cells + 1) * (cells + 1)),
        upper_(lower_.size()), lower_grad_(lower_.size()), upper_grad_(lower_.size()) {}

  static std::uint64_t workingBytes(int cells) {
    const std::uint64_t slice =
        static_cast<std::uint64_t>(cells + 1) * (cells + 1) * (sizeof(double) + sizeof(glm::vec3));
    // Worst case per row: 2 triangles in each of 6 tetrahedra of each cube.
    const std::uint64_t row = 12ull * cells * 3 * (sizeof(dvec3) + sizeof(glm::vec3));
    return 2 * slice + row;
  }

  bool done() const { return k_ >= n_; }

  // Emits (or counts) the next row of cubes; returns its triangle count.
  std::uint64_t row(TriangleBatch* out, std::uint64_t* degenerate) {
    assert(!done());
    if (j_ == 0) {
      if (k_ == 0) fillSlice(upper_, upper_grad_, 0);
      std::swap(lower_, upper_);
      std::swap(lower_grad_, upper_grad_);
      fillSlice(upper_, upper_grad_, k_ + 1);
    }
    std::uint64_t count = 0;
    const std::size_t stride = static_cast<std::size_t>(n_) + 1;
    for (int i = 0; i < n_; ++i) {
      Cube q;
      bool any_in = false, any_out = false;
      for (int v = 0; v < 8; ++v) {
        const std::size_t idx = static_cast<std::size_t>(j_ + ((v >> 1) & 1)) * stride + i + (v & 1);
        q.f[v] = ((v & 4) ? upper_ : lower_)[idx];
        (q.f[v] < 0.0 ? any_in : any_out) = true;
      }
      if (!(any_in && any_out)) continue;
      if (out != nullptr) {
        for (int v = 0; v < 8; ++v) {
          const std::size_t idx = static_cast<std::size_t>(j_ + ((v >> 1) & 1)) * stride + i + (v & 1);
          q.grad[v] = ((v & 4) ? upper_grad_ : lower_grad_)[idx];
        }
      }
      for (const auto& tet : kTets) count += tetrahedron(tet, q, i, out, degenerate);
    }
    if (++j_ == n_) {
      j_ = 0;
      ++k_;
    }
    return count;
  }

 private:
  dvec3 point(int i, int j, int k) const { return {-kHalf + i * h_, -kHalf + j * h_, -kHalf + k * h_}; }

  struct Cube {
    double f[8];
    glm::vec3 grad[8];
  };

  void fillSlice(std::vector<double>& slice, std::vector<glm::vec3>& grad, int k) const {
    std::size_t idx = 0;
    for (int j = 0; j <= n_; ++j) {
      for (int i = 0; i <= n_; ++i, ++idx) slice[idx] = field_.value(point(i, j, k), grad[idx]);
    }
  }

  // Unit normal: the gradient interpolated like the position; +z where it
  // vanishes.
  static glm::vec3 unitOr(const glm::vec3& g) {
    const float len = std::sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
    if (!(len > 1e-30f)) return {0.0f, 0.0f, 1.0f};
    return g / len;
  }

  dvec3 corner(int i, int v) const { return point(i + (v & 1), j_ + ((v >> 1) & 1), k_ + ((v >> 2) & 1)); }

  // The surface point on the cube edge a-b (corner numbers) and its normal,
  // computed from the lower-numbered corner so that both tetrahedra (and
  // cubes) that share the edge get the same bits.
  dvec3 edgePoint(int i, int a, int b, const Cube& q, glm::vec3& normal) const {
    if (a > b) std::swap(a, b);
    const double t = q.f[a] / (q.f[a] - q.f[b]);
    const dvec3 pa = corner(i, a), pb = corner(i, b);
    const float tf = static_cast<float>(t);
    normal = unitOr(q.grad[a] + tf * (q.grad[b] - q.grad[a]));
    return pa + t * (pb - pa);
  }

  std::uint64_t tetrahedron(const int tet[4], const Cube& q, int i, TriangleBatch* out,
                            std::uint64_t* degenerate) {
    int in[4], outside[4];
    int n_in = 0, n_out = 0;
    for (int v = 0; v < 4; ++v) {
      if (q.f[tet[v]] < 0.0) {
        in[n_in++] = tet[v];
      } else {
        outside[n_out++] = tet[v];
      }
    }
    if (n_in == 0 || n_out == 0) return 0;
    const int tris = n_in == 2 ? 2 : 1;
    if (out == nullptr) return tris;
    dvec3 p[4];
    glm::vec3 nrm[4];
    if (n_in == 1) {
      for (int v = 0; v < 3; ++v) p[v] = edgePoint(i, in[0], outside[v], q, nrm[v]);
    } else if (n_out == 1) {
      for (int v = 0; v < 3; ++v) p[v] = edgePoint(i, outside[0], in[v], q, nrm[v]);
    } else {
      // A quad around the tetrahedron: in0-out0, in0-out1, in1-out1, in1-out0.
      p[0] = edgePoint(i, in[0], outside[0], q, nrm[0]);
      p[1] = edgePoint(i, in[0], outside[1], q, nrm[1]);
      p[2] = edgePoint(i, in[1], outside[1], q, nrm[2]);
      p[3] = edgePoint(i, in[1], outside[0], q, nrm[3]);
    }
    std::uint64_t emitted = 0;
    for (int t = 0; t < tris; ++t) {
      dvec3 a = p[0], b = p[t + 1], c = p[t + 2];
      if (a == b || b == c || a == c) {
        ++*degenerate;
        continue;
      }
      glm::vec3 na = nrm[0], nb = nrm[t + 1], nc = nrm[t + 2];
      // Counter-clockwise seen from outside: flip against the mean normal.
      const dvec3 cross = glm::cross(b - a, c - a);
      const dvec3 mean = dvec3(na) + dvec3(nb) + dvec3(nc);
      if (cross.x * mean.x + cross.y * mean.y + cross.z * mean.z < 0.0) {
        std::swap(b, c);
        std::swap(nb, nc);
      }
      out->corners.push_back(a);
      out->corners.push_back(b);
      out->corners.push_back(c);
      out->normals.push_back(na);
      out->normals.push_back(nb);
      out->normals.push_back(nc);
      ++emitted;
    }
    return emitted;
  }

  const Field& field_;
  int n_;
  double h_;
  int j_ = 0, k_ = 0;  // next row and slab
  std::vector<double> lower_, upper_;  // field on slices k_ and k_ + 1
  std::vector<glm::vec3> lower_grad_, upper_grad_;  // its gradient there
};

std::uint64_t countTriangles(const Field& field, int cells) {
  Marcher m(field, cells);
  std::uint64_t total = 0;
  while (!m.done()) total += m.row(nullptr, nullptr);
  return total;
}

int predict(int cells, std::uint64_t counted, double goal) {
  const double c = std::max<double>(static_cast<double>(counted), 1.0);
  const double n = static_cast<double>(cells) * std::sqrt(goal / c);
  return static_cast<int>(std::clamp(std::floor(n + 0.5), 4.0, 1.0e5));
}

class IsosurfaceSource final : public TriangleSource {
 public:
  IsosurfaceSource(const IsosurfaceOptions& options, const IsosurfacePlan& plan)
      : field_(options.seed), plan_(plan), marcher_(field_, plan.cells), seed_(options.seed) {}

  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    assert(max_triangles > 0);
    out.clear();
    while (out.triangleCount() < max_triangles) {
      if (pos_ == row_.triangleCount()) {
        if (marcher_.done()) break;
        row_.clear();
        pos_ = 0;
        marcher_.row(&row_, &report_.degenerate_dropped);
        continue;
      }
      const std::size_t take = std::min(max_triangles - out.triangleCount(), row_.triangleCount() - pos_);
      out.corners.insert(out.corners.end(), row_.corners.begin() + 3 * pos_,
                         row_.corners.begin() + 3 * (pos_ + take));
      out.normals.insert(out.normals.end(), row_.normals.begin() + 3 * pos_,
                         row_.normals.begin() + 3 * (pos_ + take));
      pos_ += take;
      report_.triangles += take;
    }
    return out.triangleCount() > 0;
  }
  bool hasNormals() const override { return true; }
  bool hasColors() const override { return false; }
  std::uint64_t progressDone() const override { return report_.triangles; }
  std::uint64_t progressTotal() const override {
    const bool ended = marcher_.done() && pos_ == row_.triangleCount();
    return ended ? report_.triangles : std::max(plan_.triangles, report_.triangles);
  }
  const ReadReport& report() const override { return report_; }
  std::string description() const override {
    return "isosurface seed " + std::to_string(seed_) + " (" + std::to_string(plan_.cells) +
           "^3 grid, about " + std::to_string(plan_.triangles) + " triangles)";
  }

 private:
  Field field_;
  IsosurfacePlan plan_;
  Marcher marcher_;
  std::uint64_t seed_;
  TriangleBatch row_;  // the current row's triangles, from pos_ on not yet handed out
  std::size_t pos_ = 0;
  ReadReport report_;
};

}  // namespace

Box3 isosurfaceBounds() {
  Box3 box;
  box.min = dvec3(-kHalf);
  box.max = dvec3(kHalf);
  return box;
}

IsosurfacePlan planIsosurface(const IsosurfaceOptions& options) {
  const Field field(options.seed);
  const double goal = static_cast<double>(std::max<std::uint64_t>(options.target_triangles, 1));
  IsosurfacePlan plan;
  std::uint64_t counted = countTriangles(field, kSmallGrid);
  int cells = predict(kSmallGrid, counted, goal);
  if (cells <= kMaxCountedGrid) {
    // Count on the predicted grid and correct, up to three times.
    int best = cells;
    std::uint64_t best_count = 0;
    double best_err = 1e300;
    for (int step = 0; step < 3; ++step) {
      const std::uint64_t c = countTriangles(field, cells);
      const double err = std::fabs(static_cast<double>(c) - goal);
      if (err < best_err) {
        best = cells;
        best_count = c;
        best_err = err;
      }
      if (err <= 0.02 * goal) break;
      const int next = predict(cells, c, goal);
      if (next == cells || next > kMaxCountedGrid) break;
      cells = next;
    }
    plan.cells = best;
    plan.triangles = best_count;
    plan.exact = true;
  } else {
    // Beyond, the cells^2 law from the largest counted grid is within 1-2%.
    counted = countTriangles(field, kMaxCountedGrid);
    plan.cells = predict(kMaxCountedGrid, counted, goal);
    const double ratio = static_cast<double>(plan.cells) / kMaxCountedGrid;
    plan.triangles = static_cast<std::uint64_t>(static_cast<double>(counted) * ratio * ratio);
  }
  plan.working_bytes = Marcher::workingBytes(plan.cells);
  return plan;
}

std::unique_ptr<TriangleSource> isosurfaceSource(const IsosurfaceOptions& options) {
  return std::make_unique<IsosurfaceSource>(options, planIsosurface(options));
}

}  // namespace tessera
