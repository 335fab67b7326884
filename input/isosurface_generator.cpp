// Isosurface benchmark generator: a warped gyroid (Schoen's G surface) cut by
// a ball, f(p) = gyroid(p) + noise(p) + shell(|p|) = 0, extracted by marching
// tetrahedra (six tetrahedra per cube around its main diagonal, so that
// neighbouring cubes split their shared faces alike and the surface has no
// cracks; see Treece, Prager and Gee, "Regularised marching tetrahedra",
// 1999). One pass over the grid, slab by slab: O(cells^3) field evaluations,
// two grid slices of memory. The gyroid's period is a fixed number of grid
// cells (about 14), so its area grows as cells and its triangles as cells^3,
// like the field evaluations: the cost per triangle does not depend on the
// target. The grid is solved from a density counted on a small grid, then the
// period is tuned (triangles go as 1/period) against counts of the final grid:
// every row for small grids, a quasi-random sample of rows (R2 sequence,
// Roberts 2018) for large ones.
#include "input/isosurface_generator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <vector>

#include <glm/geometric.hpp>

#include "input/plant_builder.h"  // Rng, sinCosTurns

namespace tessera {

namespace {

using glm::dvec3;

constexpr double kHalf = 50.0;            // the grid spans [-kHalf, kHalf]^3
constexpr double kBall = 45.0;            // radius where the shell term takes over
constexpr double kShell = 3.0;            // shell term at kBall, beyond |gyroid + noise|
constexpr int kWaves = 3;                 // noise terms
constexpr double kCellsPerPeriod = 14.0;  // nominal gyroid period in grid cells
constexpr double kMinCellsPerPeriod = 8.0, kMaxCellsPerPeriod = 24.0;
constexpr int kMinCells = 16;      // coarsest grid
constexpr int kMaxCells = 4096;    // finest grid (about 4e10 triangles)
constexpr int kDensityGrid = 48;   // grid of the first density count
constexpr int kSampleRows = 4096;  // rows counted on a larger grid
// Largest grid whose every row is counted: beyond, the sample costs less
// (4 rows of field values per sampled row against one per row).
constexpr int kMaxCountedGrid = 127;

// The scalar field and its gradient at the points of a grid of `cells`^3
// cells over the box; parameters drawn from the seed. Every term is a sine of
// a sum of per-axis angles, so the sines and cosines of each axis's grid
// coordinates are tabulated once (O(cells)) and a value costs a few dozen
// multiplications by the angle-sum formulas, no sine.
class Field {
 public:
  Field(std::uint64_t seed, double period_m, int cells) : period_(period_m), cells_(cells), h_(2.0 * kHalf / cells) {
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
    const dvec3 offset(rng.uniform(), rng.uniform(), rng.uniform());  // gyroid shift, turns
    for (int a = 0; a < 3; ++a) {
      axis_[a].resize(static_cast<std::size_t>(cells) + 1);
      for (int t = 0; t <= cells; ++t) {
        const double x = coordinate(t);
        AxisTerms& e = axis_[a][static_cast<std::size_t>(t)];
        plant::sinCosTurns(x / period_ + offset[a], e.s, e.c);
        for (int w = 0; w < kWaves; ++w) {
          plant::sinCosTurns(waves_[w].k[a] * x + (a == 0 ? waves_[w].phase : 0.0), e.ws[w], e.wc[w]);
        }
      }
    }
  }

  double coordinate(int t) const { return -kHalf + t * h_; }

  // f at grid point (i, j, k), each in [0, cells], and its gradient in `grad`.
  double value(int i, int j, int k, glm::vec3& grad) const {
    const AxisTerms& ex = axis_[0][static_cast<std::size_t>(i)];
    const AxisTerms& ey = axis_[1][static_cast<std::size_t>(j)];
    const AxisTerms& ez = axis_[2][static_cast<std::size_t>(k)];
    constexpr double kTurn = 6.283185307179586;
    const double kg = kTurn / period_;
    double f = ex.s * ey.c + ey.s * ez.c + ez.s * ex.c;
    dvec3 g(kg * (ex.c * ey.c - ez.s * ex.s), kg * (ey.c * ez.c - ex.s * ey.s), kg * (ez.c * ex.c - ey.s * ez.s));
    for (int w = 0; w < kWaves; ++w) {
      // sin and cos of (x + y + z) from those of x, y and z.
      const double sxy = ex.ws[w] * ey.wc[w] + ex.wc[w] * ey.ws[w];
      const double cxy = ex.wc[w] * ey.wc[w] - ex.ws[w] * ey.ws[w];
      const double sn = sxy * ez.wc[w] + cxy * ez.ws[w];
      const double cs = cxy * ez.wc[w] - sxy * ez.ws[w];
      f += waves_[w].amplitude * sn;
      g += (waves_[w].amplitude * cs * kTurn) * waves_[w].k;
    }
    const dvec3 p(coordinate(i), coordinate(j), coordinate(k));
    const double r2 = (p.x * p.x + p.y * p.y + p.z * p.z) / (kBall * kBall);
    const double r6 = r2 * r2 * r2;
    g += (8.0 * kShell * r6 / (kBall * kBall)) * p;
    grad = glm::vec3(g);
    return f + kShell * r6 * r2 - 0.3;
  }

  int cells() const { return cells_; }

 private:
  struct Wave {
    dvec3 k;
    double phase = 0.0, amplitude = 0.0;
  };
  // Sines and cosines of one axis coordinate: the gyroid's, each wave's.
  struct AxisTerms {
    double s = 0.0, c = 0.0;
    double ws[kWaves] = {}, wc[kWaves] = {};
  };
  double period_;  // gyroid period, metres
  int cells_;
  double h_;
  Wave waves_[kWaves];
  std::vector<AxisTerms> axis_[3];
};

// Triangles that marching tetrahedra makes in a cube with corner values `f`.
int cubeTriangles(const double f[8]);

// The six tetrahedra of a cube around its diagonal 0-7 (corner bits: x 1,
// y 2, z 4), each as a path 0 -> one axis -> two axes -> 7.
constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

int cubeTriangles(const double f[8]) {
  int count = 0;
  for (const auto& tet : kTets) {
    int n_in = 0;
    for (int v = 0; v < 4; ++v) n_in += f[tet[v]] < 0.0;
    count += n_in == 2 ? 2 : (n_in == 1 || n_in == 3 ? 1 : 0);
  }
  return count;
}

// Marches the grid of `cells`^3 over the box, slab by slab and row by row.
// With `out` null it only counts.
class Marcher {
 public:
  explicit Marcher(const Field& field)
      : field_(field),
        n_(field.cells()),
        lower_(static_cast<std::size_t>(n_ + 1) * (n_ + 1)),
        upper_(lower_.size()),
        lower_grad_(lower_.size()),
        upper_grad_(lower_.size()) {}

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
  dvec3 point(int i, int j, int k) const { return {field_.coordinate(i), field_.coordinate(j), field_.coordinate(k)}; }

  struct Cube {
    double f[8];
    glm::vec3 grad[8];
  };

  void fillSlice(std::vector<double>& slice, std::vector<glm::vec3>& grad, int k) const {
    std::size_t idx = 0;
    for (int j = 0; j <= n_; ++j) {
      for (int i = 0; i <= n_; ++i, ++idx) slice[idx] = field_.value(i, j, k, grad[idx]);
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

  std::uint64_t tetrahedron(const int tet[4], const Cube& q, int i, TriangleBatch* out, std::uint64_t* degenerate) {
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
  int j_ = 0, k_ = 0;                               // next row and slab
  std::vector<double> lower_, upper_;               // field on slices k_ and k_ + 1
  std::vector<glm::vec3> lower_grad_, upper_grad_;  // its gradient there
};

std::uint64_t countTriangles(const Field& field) {
  Marcher m(field);
  std::uint64_t total = 0;
  while (!m.done()) total += m.row(nullptr, nullptr);
  return total;
}

// Estimates the triangles of the whole grid from kSampleRows rows of cubes
// (j, k) spread by the R2 sequence, which does not alias with the gyroid's
// period as a regular stride would. Each row costs 4 (cells + 1) field values.
std::uint64_t sampleTriangles(const Field& field) {
  constexpr double kA1 = 0.7548776662466927, kA2 = 0.5698402909980532;  // 1/g, 1/g^2; g^3 = g + 1
  const int cells = field.cells();
  const std::size_t stride = static_cast<std::size_t>(cells) + 1;
  std::vector<double> f(4 * stride);  // the rows (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1)
  glm::vec3 unused_grad;
  std::uint64_t sampled = 0;
  for (int r = 0; r < kSampleRows; ++r) {
    const double u = 0.5 + kA1 * r, v = 0.5 + kA2 * r;
    const int j = std::min(cells - 1, static_cast<int>((u - std::floor(u)) * cells));
    const int k = std::min(cells - 1, static_cast<int>((v - std::floor(v)) * cells));
    for (int q = 0; q < 4; ++q) {
      for (int i = 0; i <= cells; ++i) f[q * stride + i] = field.value(i, j + (q & 1), k + (q >> 1), unused_grad);
    }
    for (int i = 0; i < cells; ++i) {
      double c[8];
      for (int vtx = 0; vtx < 8; ++vtx) {
        // Corner bits: x 1, y 2, z 4; rows q = y + 2 z.
        c[vtx] = f[static_cast<std::size_t>((vtx >> 1) & 3) * stride + i + (vtx & 1)];
      }
      sampled += static_cast<std::uint64_t>(cubeTriangles(c));
    }
  }
  const double rows = static_cast<double>(cells) * cells;
  return static_cast<std::uint64_t>(std::llround(static_cast<double>(sampled) * rows / kSampleRows));
}

double periodMetres(int cells, double cells_per_period) { return cells_per_period * 2.0 * kHalf / cells; }

class IsosurfaceSource final : public TriangleSource {
 public:
  IsosurfaceSource(const IsosurfaceOptions& options, const IsosurfacePlan& plan)
      : field_(options.seed, plan.period_m, plan.cells), plan_(plan), marcher_(field_), seed_(options.seed) {}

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
      out.corners.insert(out.corners.end(), row_.corners.begin() + 3 * pos_, row_.corners.begin() + 3 * (pos_ + take));
      out.normals.insert(out.normals.end(), row_.normals.begin() + 3 * pos_, row_.normals.begin() + 3 * (pos_ + take));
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
    char period[32];
    std::snprintf(period, sizeof period, "%.3f", plan_.period_m);
    return "isosurface seed " + std::to_string(seed_) + " (" + std::to_string(plan_.cells) + "^3 grid, period " +
           period + " m, about " + std::to_string(plan_.triangles) + " triangles)";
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

// Only + - * / and comparisons below: the plan, and so the stream, must not
// depend on the platform's libm.
IsosurfacePlan planIsosurface(const IsosurfaceOptions& options) {
  const double goal = static_cast<double>(std::max<std::uint64_t>(options.target_triangles, 1));
  // Triangles per cell at the nominal period, from a small grid.
  const double density =
      static_cast<double>(
          std::max<std::uint64_t>(countTriangles(
                                      Field(options.seed, periodMetres(kDensityGrid, kCellsPerPeriod), kDensityGrid)),
                                  1)) /
      (static_cast<double>(kDensityGrid) * kDensityGrid * kDensityGrid);
  // The grid whose cube is nearest the goal at that density.
  int cells = kMinCells;
  auto cube = [](int n) { return static_cast<double>(n) * n * n; };
  while (cells < kMaxCells && density * cube(cells + 1) < goal) ++cells;
  if (cells < kMaxCells && goal - density * cube(cells) > density * cube(cells + 1) - goal) ++cells;
  const bool exact = cells <= kMaxCountedGrid;
  // The period makes up for the grid's rounding and the density's error:
  // triangles go about as 1/period; then secant steps on the counts.
  double cells_per_period = kCellsPerPeriod * density * cube(cells) / goal;
  double prev_cpp = 0.0, prev_count = 0.0;
  IsosurfacePlan best;
  double best_err = 1e300;
  for (int step = 0; step < 3; ++step) {
    cells_per_period = std::clamp(cells_per_period, kMinCellsPerPeriod, kMaxCellsPerPeriod);
    const Field field(options.seed, periodMetres(cells, cells_per_period), cells);
    const std::uint64_t counted = exact ? countTriangles(field) : sampleTriangles(field);
    const double count = static_cast<double>(counted);
    const double err = std::fabs(count - goal);
    if (err < best_err) {
      best_err = err;
      best.cells = cells;
      best.period_m = periodMetres(cells, cells_per_period);
      best.triangles = counted;
    }
    if (err <= 0.01 * goal || counted == 0) break;
    double next = cells_per_period * count / goal;
    if (step > 0 && count != prev_count) {
      const double secant = cells_per_period + (goal - count) * (cells_per_period - prev_cpp) / (count - prev_count);
      if (secant > 0.5 * cells_per_period && secant < 2.0 * cells_per_period) next = secant;
    }
    prev_cpp = cells_per_period;
    prev_count = count;
    if (next == cells_per_period) break;
    cells_per_period = next;
  }
  best.exact = exact;
  best.working_bytes = Marcher::workingBytes(best.cells);
  return best;
}

std::unique_ptr<TriangleSource> isosurfaceSource(const IsosurfaceOptions& options) {
  return std::make_unique<IsosurfaceSource>(options, planIsosurface(options));
}

}  // namespace tessera
