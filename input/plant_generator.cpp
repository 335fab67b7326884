// Procedural industrial plant: a road grid splits the site into plots lined
// with pipe racks and filled with cells of tanks, steel process modules,
// buildings and stacks, bridged by pipes over the roads. The triangle budget
// is met by solving for one "richness" factor with counting-only passes
// (secant steps on an almost linear count), then topping up with small items.
// Cost: O(triangles) to emit, plus about six counting passes of O(items).
//
// Sections:
//   [SITE]    roads, plots and the open corridors (documented for camera paths)
//   [DETAIL]  tessellation and feature levels chosen from the target count
//   [UNITS]   racks, bridges, tanks, modules, buildings, stacks, filler
//   [BUDGET]  solving for the richness, then emitting
#include "input/plant_generator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include <glm/geometric.hpp>

#include "input/plant_builder.h"
#include "input/plant_stream.h"

namespace tessera {

namespace {

using glm::dvec3;
using plant::MeshBuilder;
using plant::PipeStyle;
using plant::ProfilePoint;
using plant::Rng;

// ---- [SITE] -----------------------------------------------------------------
//
// Open corridors, kept free of any solid for fly-through camera paths: the
// roads. Within them the ground (z = 0) and road markings (z <= 0.03) are the
// only geometry for 0.05 <= z <= kClearZ (12 m), over their whole length:
//   |y| < 7 and |x| < 7                                   the main roads
//   |y - 60|, |y + 60|, |x - 60|, |x + 60| < 5            the ring roads
// Pipe bridges cross the roads with their undersides at kBridgeZ (12.5 m) and
// their tops below 14 m, only within a block's length less kStripWidth + 1.5
// at either end (|c| in (14, 48) or (72, 93) along the road); so a camera at
// z = 2..10 on a road centre line never meets a solid. The roads cross at
// (0, 0), (+-60, 0), (0, +-60) and (+-60, +-60), where paths can turn. Racks and cells keep kRoadMargin from a road
// edge; the bridge portals' columns stand 0.25 m from it.

constexpr double kSiteHalf = 100.0;
constexpr double kSiteTop = 40.0;
constexpr double kClearZ = 12.0;   // roads are free of solids below this
constexpr double kBridgeZ = 12.5;  // underside of the bridge beams
static_assert(kBridgeZ > kClearZ, "bridges must clear the corridors");
// Roads between the four plot columns (and rows): centre and half width.
constexpr double kRoadCenter[3] = {-60.0, 0.0, 60.0};
constexpr double kRoadHalf[3] = {5.0, 7.0, 5.0};
constexpr int kMainRoad = 1;
// Plot extents along either axis, road edge to road edge.
constexpr double kPlotLo[4] = {-100.0, -55.0, 7.0, 65.0};
constexpr double kPlotHi[4] = {-65.0, -7.0, 55.0, 100.0};
constexpr double kRoadMargin = 0.6;  // plots start this far from a road edge
constexpr double kEdgeMargin = 0.5;  // and end this far from the site edge
constexpr double kStripWidth = 6.0;  // pipe rack strips along the roads
constexpr double kStripGap = 1.0;    // between a strip and the cells behind it

enum class PlotKind { kTankFarm, kProcess, kUtility };
enum Side { kWest, kEast, kSouth, kNorth };

struct Rect {
  double x0, y0, x1, y1;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
};

struct Strip {
  Rect rect;
  bool along_x;  // runs along x (faces a road at constant y)
  int inward;    // +1 or -1: direction from the road into the plot, across the strip
};

struct Plot {
  int ix, iy;
  PlotKind kind;
  Rect area;      // inside the margins
  Rect interior;  // behind the strips
  bool strip[4] = {false, false, false, false};
  Strip strips[4];
};

// ---- [DETAIL] ---------------------------------------------------------------

// Everything that depends on the target only (not on the richness), so that
// the counting passes see an almost linear count.
struct Detail {
  int segments;        // pipes with radius >= kThinPipe
  int thin_segments;   // thinner pipes
  int tank_segments;   // tanks, vessels, stacks
  int bend_pieces;     // per 90 degree bend
  double cell_m;       // pitch of the unit cells inside plots
  double bay_m;        // column spacing of racks and modules
  double max_piece_m;  // longest straight tube piece
  bool ring_strips;    // racks along the ring roads, and bridges over them
  bool longitudinals;  // rack beams along the strip
  bool flanges;
  bool rungs;       // ladder rungs and stair steps every 0.25 m
  bool ibeams;      // columns as three-plate I sections
  double post_m;    // railing post spacing
  double ground_m;  // largest ground quad
};
constexpr double kThinPipe = 0.12;

// sqrt(sqrt(x)), exact operations only.
double fourthRoot(double x) { return std::sqrt(std::sqrt(x)); }

Detail detailFor(std::uint64_t target) {
  Detail d{};
  d.segments = target < 150'000      ? 8
               : target < 600'000    ? 12
               : target < 4'000'000  ? 16
               : target < 15'000'000 ? 20
               : target < 40'000'000 ? 24
                                     : 32;
  d.thin_segments = std::max(8, d.segments / 2);
  d.tank_segments = 2 * d.segments;
  d.bend_pieces = std::max(3, d.segments / 4);
  const double t = static_cast<double>(std::max<std::uint64_t>(target, 1));
  d.cell_m = std::clamp(30.0 * fourthRoot(20'000.0 / t), 6.0, 30.0);
  d.bay_m = target < 100'000 ? 12.0 : 6.0;
  d.max_piece_m = target < 100'000 ? 12.0 : target < 5'000'000 ? 6.0 : 3.0;
  d.ring_strips = target >= 60'000;
  d.longitudinals = target >= 100'000;
  d.flanges = target >= 1'000'000;
  d.rungs = target >= 400'000;
  d.ibeams = target >= 3'000'000;
  d.post_m = target < 100'000 ? 6.0 : target < 300'000 ? 3.6 : 1.8;
  d.ground_m = target < 100'000 ? 20.0 : 10.0;
  return d;
}

// ---- Colours ----------------------------------------------------------------

constexpr Rgba8 rgb(int r, int g, int b) {
  return Rgba8{static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g), static_cast<std::uint8_t>(b), 255};
}
constexpr Rgba8 kConcrete = rgb(156, 156, 150);
constexpr Rgba8 kAsphalt = rgb(68, 70, 74);
constexpr Rgba8 kMarking = rgb(228, 228, 222);
constexpr Rgba8 kTankWhite = rgb(226, 226, 220);
constexpr Rgba8 kTankGrey = rgb(184, 187, 190);
constexpr Rgba8 kSteelRed = rgb(122, 42, 36);
constexpr Rgba8 kSteelGrey = rgb(82, 84, 88);
constexpr Rgba8 kGalvanized = rgb(162, 164, 166);
constexpr Rgba8 kGrating = rgb(168, 160, 112);
constexpr Rgba8 kRailing = rgb(222, 182, 40);
constexpr Rgba8 kPump = rgb(40, 82, 150);
constexpr Rgba8 kMotor = rgb(58, 120, 72);
constexpr Rgba8 kVessel = rgb(196, 198, 200);
constexpr Rgba8 kRoof = rgb(92, 92, 98);
constexpr Rgba8 kWindow = rgb(40, 60, 86);
constexpr Rgba8 kWall[3] = {rgb(204, 192, 168), rgb(164, 182, 200), rgb(190, 190, 184)};
constexpr Rgba8 kPipeColors[7] = {rgb(228, 188, 38),  rgb(190, 40, 34),   rgb(58, 140, 70), rgb(48, 90, 170),
                                  rgb(150, 150, 150), rgb(214, 214, 208), rgb(220, 120, 40)};

Rgba8 vary(Rgba8 c, Rng& rng, int amount) {
  auto channel = [&](std::uint8_t v) {
    const int x = static_cast<int>(v) + rng.below(2 * amount + 1) - amount;
    return static_cast<std::uint8_t>(std::clamp(x, 0, 255));
  };
  Rgba8 out = c;
  out.r = channel(c.r);
  out.g = channel(c.g);
  out.b = channel(c.b);
  return out;
}

Rgba8 pipeColor(Rng& rng) {
  // Weights: yellow 3, red 2, green 2, blue 2, grey 3, white 1, orange 1.
  static constexpr int kPick[14] = {0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4, 5, 6};
  return vary(kPipeColors[kPick[rng.below(14)]], rng, 10);
}

double pipeRadius(Rng& rng) {
  static constexpr double kRadii[8] = {0.05, 0.07, 0.09, 0.11, 0.14, 0.18, 0.22, 0.28};
  return kRadii[rng.below(8)];
}

int roundCount(double x) { return static_cast<int>(std::floor(x + 0.5)); }

// ---- [UNITS] ----------------------------------------------------------------
//
// Determinism rule: never draw twice from a stream within one function call's
// arguments (their evaluation order differs between compilers); draw into
// locals first.

class PlantLayout {
 public:
  PlantLayout(MeshBuilder& builder, const Detail& detail, double richness, std::uint64_t seed)
      : b_(builder), d_(detail), r_(richness), seed_(seed) {}

  void build();
  void fill(std::uint64_t triangles);

  // build() in pieces, for streaming: prepare(), then buildUnit(u) for u in
  // [0, unitCount()): the ground, each plot's racks and each of its cells,
  // the bridges. Every unit draws from its own seeded streams, so the pieces
  // are exactly build()'s output in build()'s order.
  void prepare();
  std::size_t unitCount() const { return units_.size(); }
  void buildUnit(std::size_t u);

 private:
  Rng stream(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) const {
    return Rng(plant::mixSeed(plant::mixSeed(plant::mixSeed(seed_, a), b), c));
  }
  PipeStyle pipeStyle(double radius) const {
    PipeStyle s;
    s.radius = radius;
    s.bend_radius = 2.0 * radius;
    s.segments = radius < kThinPipe ? d_.thin_segments : d_.segments;
    s.bend_pieces = d_.bend_pieces;
    s.max_piece_m = d_.max_piece_m;
    s.flanges = d_.flanges;
    return s;
  }
  // Whether a unit is built at all: at low richness only some are, so that
  // small targets still fit; from richness 0.75 on, all are.
  bool present(Rng& rng) const { return rng.uniform() < std::min(1.0, 0.25 + r_); }
  void column(const dvec3& base, double height, double size, Rgba8 color);
  void railing(const dvec3& a, const dvec3& b, bool posts_at_end, Rgba8 color);
  void ladder(const dvec3& base, const dvec3& out, double height);
  void stairs(const dvec3& start, const dvec3& dir, double rise, Rgba8 color);

  void layoutPlots();
  void ground();
  void rackStrip(const Plot& plot, int side);
  void bridges();
  void cell(const Plot& plot, const Rect& rect, int index);
  void tankCell(const Rect& rect, Rng& rng);
  void tank(const dvec3& centre, double radius, double height, double reach, Rng& rng);
  void moduleCell(const Rect& rect, Rng& rng);
  void equipment(const Rect& area, double z, double max_height, Rng& rng);
  void buildingCell(const Rect& rect, Rng& rng);
  void stackCell(const Rect& rect, Rng& rng);

  MeshBuilder& b_;
  Detail d_;
  double r_;
  std::uint64_t seed_;
  std::vector<Plot> plots_;
  struct Unit {
    enum Kind : std::uint8_t { kGround, kRacks, kCell, kBridges } kind;
    int plot = 0;
    int i = 0, j = 0, nx = 0, ny = 0;  // kCell: the cell in its plot's grid
  };
  std::vector<Unit> units_;
};

void PlantLayout::layoutPlots() {
  Rng rng = stream(1);
  // 16 plots: 4 tank farms, 8 process areas, 4 utility areas, shuffled.
  PlotKind kinds[16];
  for (int i = 0; i < 16; ++i) {
    kinds[i] = i < 4 ? PlotKind::kTankFarm : i < 12 ? PlotKind::kProcess : PlotKind::kUtility;
  }
  for (int i = 15; i > 0; --i) std::swap(kinds[i], kinds[rng.below(i + 1)]);

  plots_.clear();
  for (int iy = 0; iy < 4; ++iy) {
    for (int ix = 0; ix < 4; ++ix) {
      Plot p{};
      p.ix = ix;
      p.iy = iy;
      p.kind = kinds[iy * 4 + ix];
      p.area = {kPlotLo[ix] + (ix == 0 ? kEdgeMargin : kRoadMargin),
                kPlotLo[iy] + (iy == 0 ? kEdgeMargin : kRoadMargin),
                kPlotHi[ix] - (ix == 3 ? kEdgeMargin : kRoadMargin),
                kPlotHi[iy] - (iy == 3 ? kEdgeMargin : kRoadMargin)};
      // A side faces road k; main-road strips always, ring-road strips by detail.
      auto wanted = [&](int road) { return road == kMainRoad || d_.ring_strips; };
      p.strip[kWest] = ix > 0 && wanted(ix - 1);
      p.strip[kEast] = ix < 3 && wanted(ix);
      p.strip[kSouth] = iy > 0 && wanted(iy - 1);
      p.strip[kNorth] = iy < 3 && wanted(iy);
      const Rect& a = p.area;
      // Strips along x span the plot; strips along y fit between them.
      const double sy0 = p.strip[kSouth] ? a.y0 + kStripWidth : a.y0;
      const double sy1 = p.strip[kNorth] ? a.y1 - kStripWidth : a.y1;
      p.strips[kSouth] = {{a.x0, a.y0, a.x1, a.y0 + kStripWidth}, true, +1};
      p.strips[kNorth] = {{a.x0, a.y1 - kStripWidth, a.x1, a.y1}, true, -1};
      p.strips[kWest] = {{a.x0, sy0, a.x0 + kStripWidth, sy1}, false, +1};
      p.strips[kEast] = {{a.x1 - kStripWidth, sy0, a.x1, sy1}, false, -1};
      const double g = kStripWidth + kStripGap;
      p.interior = {a.x0 + (p.strip[kWest] ? g : 0.0), a.y0 + (p.strip[kSouth] ? g : 0.0),
                    a.x1 - (p.strip[kEast] ? g : 0.0), a.y1 - (p.strip[kNorth] ? g : 0.0)};
      plots_.push_back(p);
    }
  }
}

void PlantLayout::ground() {
  // Concrete plots and asphalt roads, cut along the road edges into pieces of
  // at most ground_m, so that no triangle spans the whole site.
  static constexpr double kBreaks[8] = {-100.0, -65.0, -55.0, -7.0, 7.0, 55.0, 65.0, 100.0};
  Rng rng = stream(2);
  for (int j = 0; j < 7; ++j) {
    for (int i = 0; i < 7; ++i) {
      const bool road = (i % 2 == 1) || (j % 2 == 1);
      const double x0 = kBreaks[i], x1 = kBreaks[i + 1], y0 = kBreaks[j], y1 = kBreaks[j + 1];
      const int nx = static_cast<int>(std::ceil((x1 - x0) / d_.ground_m));
      const int ny = static_cast<int>(std::ceil((y1 - y0) / d_.ground_m));
      b_.groundGrid(x0, y0, x1, y1, 0.0, nx, ny, vary(road ? kAsphalt : kConcrete, rng, 6));
    }
  }
  // Dashed centre lines, interrupted at crossings.
  for (int k = 0; k < 3; ++k) {
    for (double s = -99.0; s + 3.0 <= 99.0; s += 8.0) {
      bool crossing = false;
      for (int m = 0; m < 3; ++m) {
        crossing =
            crossing || (s + 3.0 > kRoadCenter[m] - kRoadHalf[m] - 1.0 && s < kRoadCenter[m] + kRoadHalf[m] + 1.0);
      }
      if (crossing) continue;
      const double c = kRoadCenter[k];
      b_.groundGrid(s, c - 0.08, s + 3.0, c + 0.08, 0.02, 1, 1, kMarking);
      b_.groundGrid(c - 0.08, s, c + 0.08, s + 3.0, 0.02, 1, 1, kMarking);
    }
  }
}

void PlantLayout::column(const dvec3& base, double height, double size, Rgba8 color) {
  const double h = 0.5 * size;
  if (!d_.ibeams) {
    b_.axisBox(base - dvec3(h, h, 0.0), base + dvec3(h, h, height), color);
    return;
  }
  const double t = 0.12 * size;  // plate thickness
  b_.axisBox(base + dvec3(-h, -h, 0.0), base + dvec3(h, -h + t, height), color);
  b_.axisBox(base + dvec3(-h, h - t, 0.0), base + dvec3(h, h, height), color);
  b_.axisBox(base + dvec3(-0.5 * t, -h + t, 0.0), base + dvec3(0.5 * t, h - t, height), color);
}

// A guard rail from a to b (same height, at floor level): top and knee rails
// and posts every post_m.
void PlantLayout::railing(const dvec3& a, const dvec3& b, bool posts_at_end, Rgba8 color) {
  const dvec3 d = b - a;
  const double len = std::sqrt(d.x * d.x + d.y * d.y);
  if (len < 0.3) return;
  b_.beam(a + dvec3(0.0, 0.0, 1.05), b + dvec3(0.0, 0.0, 1.05), 0.05, 0.05, color);
  b_.beam(a + dvec3(0.0, 0.0, 0.55), b + dvec3(0.0, 0.0, 0.55), 0.04, 0.04, color);
  const int spans = std::max(1, static_cast<int>(std::ceil(len / d_.post_m)));
  for (int k = 0; k <= spans; ++k) {
    if (k == spans && !posts_at_end) break;
    const dvec3 p = a + d * (static_cast<double>(k) / spans);
    b_.axisBox(p + dvec3(-0.03, -0.03, 0.0), p + dvec3(0.03, 0.03, 1.08), color);
  }
}

// A fixed ladder from base up `height`, its rails side by side across `out`
// (the horizontal direction away from the wall).
void PlantLayout::ladder(const dvec3& base, const dvec3& out, double height) {
  const dvec3 side(-out.y, out.x, 0.0);
  const dvec3 top(0.0, 0.0, height);
  for (double s : {-0.22, 0.22}) {
    const dvec3 p = base + side * s;
    b_.beam(p, p + top, 0.05, 0.05, kRailing, out);
  }
  if (d_.rungs) {
    for (double z = 0.3; z < height - 0.1; z += 0.3) {
      b_.beam(base - side * 0.22 + dvec3(0.0, 0.0, z), base + side * 0.22 + dvec3(0.0, 0.0, z), 0.03, 0.03, kRailing);
    }
  }
}

// A 45 degree stair flight starting at `start` (its centre line on the lower
// floor) going along the horizontal unit `dir` and up `rise`; 0.9 m wide.
void PlantLayout::stairs(const dvec3& start, const dvec3& dir, double rise, Rgba8 color) {
  const dvec3 side(-dir.y, dir.x, 0.0);
  const dvec3 end = start + dir * rise + dvec3(0.0, 0.0, rise);
  const dvec3 lift(0.0, 0.0, 0.2);  // the stringer's lower edge stays on the floor
  for (double s : {-0.45, 0.45}) {
    b_.beam(start + side * s + lift, end + side * s + lift, 0.05, 0.25, color);
  }
  const double step = d_.rungs ? 0.25 : 0.5;
  const int steps = std::max(1, roundCount(rise / step));
  for (int k = 1; k < steps; ++k) {
    const double t = rise * k / steps;
    const dvec3 c = start + dir * t + dvec3(0.0, 0.0, t + 0.05);
    b_.beam(c - side * 0.43, c + side * 0.43, 0.25, 0.04, kGrating);
  }
  railing(start + side * 0.45, end + side * 0.45, true, kRailing);
}

// A pipe rack along one plot side: portal frames every bay, one to four
// tiers of pipes that turn into the plot and down at their ends.
void PlantLayout::rackStrip(const Plot& plot, int side) {
  const Strip& s = plot.strips[side];
  Rng rng = stream(10, plot.iy * 4 + plot.ix, side);
  if (!present(rng)) return;
  const Rect& r = s.rect;
  // Local frame: `along` the strip, `across` from the road side inward.
  const double length = s.along_x ? r.width() : r.height();
  if (length < 4.0) return;
  const dvec3 along = s.along_x ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
  const dvec3 across = s.along_x ? dvec3(0, s.inward, 0) : dvec3(s.inward, 0, 0);
  // Road-side edge, at the strip start.
  const dvec3 origin =
      s.along_x ? dvec3(r.x0, s.inward > 0 ? r.y0 : r.y1, 0.0) : dvec3(s.inward > 0 ? r.x0 : r.x1, r.y0, 0.0);
  auto at = [&](double a, double c, double z) { return origin + along * a + across * c + dvec3(0, 0, z); };

  const int tiers = std::clamp(1 + static_cast<int>(std::floor(r_ * rng.uniform(0.3, 0.7))), 1, 4);
  const double tier_z0 = 4.5, tier_dz = 2.0;
  const double top = tier_z0 + tier_dz * (tiers - 1);
  const Rgba8 steel = vary(rng.chance(0.5) ? kSteelRed : kSteelGrey, rng, 8);
  const int bays = std::max(1, roundCount((length - 0.6) / d_.bay_m));
  const double c0 = 0.5, c1 = kStripWidth - 0.5;  // column lines across the strip
  for (int k = 0; k <= bays; ++k) {
    const double a = 0.3 + (length - 0.6) * k / bays;
    column(at(a, c0, 0.0), top + 0.15, 0.3, steel);
    column(at(a, c1, 0.0), top + 0.15, 0.3, steel);
    for (int t = 0; t < tiers; ++t) {
      const double z = tier_z0 + tier_dz * t - 0.125;
      b_.beam(at(a, c0 - 0.15, z), at(a, c1 + 0.15, z), 0.25, 0.25, steel);
    }
    if (d_.longitudinals && k < bays) {
      const double a1 = 0.3 + (length - 0.6) * (k + 1) / bays;
      for (double c : {c0, c1}) b_.beam(at(a, c, top - 0.125), at(a1, c, top - 0.125), 0.2, 0.25, steel);
    }
  }
  // Pipes, packed across each tier from the plot side (c1) towards the road.
  // A pipe that turns into the plot crosses the lanes nearer the plot, so
  // those end earlier: the inset from the strip ends grows towards the plot.
  for (int t = 0; t < tiers; ++t) {
    const int wanted = std::max(1, roundCount(r_ * rng.uniform(0.5, 1.5)));
    double c = c1 - 0.1;
    for (int p = 0; p < wanted; ++p) {
      const double rad = pipeRadius(rng);
      const Rgba8 color = pipeColor(rng);
      const bool turn_start = rng.chance(0.6), turn_end = rng.chance(0.6);
      if (c - 2.0 * rad < c0 - 0.3) break;  // tier full
      const double cc = c - rad;
      c -= 2.0 * rad + 0.12;
      const double z = tier_z0 + tier_dz * t + rad;
      const double inset = std::min(0.5 + 0.6 * (cc - c0 + 0.3) + 0.35 * t, 0.45 * length - 1.0);
      if (inset < 0.3) continue;
      const double a0 = inset, a1 = length - inset;
      const double out_c = kStripWidth + 0.2 + 0.2 * t;  // where turned pipes come down
      const double ground_z = rad + 0.25;
      std::vector<dvec3> path;
      if (turn_start) {
        path = {at(a0, out_c, ground_z), at(a0, out_c, z), at(a0, cc, z)};
      } else {
        path = {at(a0, cc, z)};
      }
      path.push_back(at(a1, cc, z));
      if (turn_end) {
        path.push_back(at(a1, out_c, z));
        path.push_back(at(a1, out_c, ground_z));
      }
      plant::pipe(b_, path, pipeStyle(rad), color);
    }
  }
}

// Pipe bridges over the roads between facing strips: two portal frames whose
// beams keep above kBridgeZ, pipes rising behind one strip and falling behind
// the other.
void PlantLayout::bridges() {
  for (int axis = 0; axis < 2; ++axis) {  // 0: roads at constant x, 1: constant y
    for (int road = 0; road < 3; ++road) {
      if (road != kMainRoad && !d_.ring_strips) continue;
      for (int seg = 0; seg < 4; ++seg) {
        Rng rng = stream(20, axis * 3 + road, seg);
        // Keep clear of the strips along the crossing roads.
        const double lo = kPlotLo[seg] + kStripWidth + 1.5, hi = kPlotHi[seg] - kStripWidth - 1.5;
        const int count = std::clamp(1 + static_cast<int>(std::floor(r_ * rng.uniform(0.1, 0.3))), 1, 3);
        const double c = kRoadCenter[road], half = kRoadHalf[road];
        // The plot edges on either side of the road (the strips' road sides).
        const double edge_a = c - half - kRoadMargin, edge_b = c + half + kRoadMargin;
        for (int k = 0; k < count; ++k) {
          if (!present(rng)) continue;
          const int pipes = std::clamp(roundCount(1.0 + r_ * rng.uniform(0.3, 0.8)), 1, 10);
          const double spacing = 0.7;
          const double span = std::max(2.4, pipes * spacing + 0.6);
          double s = lo + (hi - lo) * (k + 0.5) / count + rng.uniform(-2.0, 2.0);
          s = std::clamp(s, lo + 0.5 * span, hi - 0.5 * span);
          auto pt = [&](double across, double along_s, double z) {
            return axis == 0 ? dvec3(across, along_s, z) : dvec3(along_s, across, z);
          };
          const Rgba8 steel = vary(kSteelGrey, rng, 8);
          for (double f : {s - 0.5 * span, s + 0.5 * span}) {
            column(pt(edge_a + 0.2, f, 0.0), kBridgeZ + 0.4, 0.3, steel);
            column(pt(edge_b - 0.2, f, 0.0), kBridgeZ + 0.4, 0.3, steel);
            b_.beam(pt(edge_a + 0.05, f, kBridgeZ + 0.2), pt(edge_b - 0.05, f, kBridgeZ + 0.2), 0.3, 0.4, steel);
          }
          b_.beam(pt(edge_a + 0.2, s - 0.5 * span, kBridgeZ + 0.2), pt(edge_a + 0.2, s + 0.5 * span, kBridgeZ + 0.2),
                  0.25, 0.3, steel);
          b_.beam(pt(edge_b - 0.2, s - 0.5 * span, kBridgeZ + 0.2), pt(edge_b - 0.2, s + 0.5 * span, kBridgeZ + 0.2),
                  0.25, 0.3, steel);
          const double fall_a = edge_a - kStripWidth - 0.5;  // behind strip A
          const double fall_b = edge_b + kStripWidth + 0.5;
          for (int p = 0; p < pipes; ++p) {
            const double rad = std::min(0.3, pipeRadius(rng));
            const Rgba8 color = pipeColor(rng);
            const double along_s = s - 0.5 * span + 0.3 + spacing * (p + 0.5);
            const double z = kBridgeZ + 0.4 + rad + 0.02;
            plant::pipe(b_,
                        {pt(fall_a, along_s, rad + 0.2), pt(fall_a, along_s, z), pt(fall_b, along_s, z),
                         pt(fall_b, along_s, rad + 0.2)},
                        pipeStyle(rad), color);
          }
        }
      }
    }
  }
}

// A vertical storage tank: shell, domed or conical roof, roof rail, ladder
// and nozzles that turn down to the ground, all within `reach` of the shell.
void PlantLayout::tank(const dvec3& centre, double radius, double height, double reach, Rng& rng) {
  const int segs = d_.tank_segments;
  const Rgba8 color = vary(rng.chance(0.7) ? kTankWhite : kTankGrey, rng, 6);
  const int shell_pieces = std::max(1, static_cast<int>(std::ceil(height / (0.5 * d_.max_piece_m))));
  std::vector<ProfilePoint> profile;
  for (int i = 0; i <= shell_pieces; ++i) {
    profile.push_back({radius, height * i / shell_pieces, 1.0, 0.0, true});
  }
  if (rng.chance(0.6)) {
    const double rise = radius * rng.uniform(0.10, 0.22);
    const double rho = (radius * radius + rise * rise) / (2.0 * rise);
    const double c = height + rise - rho;
    const int lat = std::max(2, segs / 8);
    for (int i = 0; i <= lat; ++i) {
      const double rr = i == lat ? 0.0 : radius * (1.0 - static_cast<double>(i) / lat);
      const double h = c + std::sqrt(std::max(0.0, rho * rho - rr * rr));
      profile.push_back({rr, h, rr / rho, (h - c) / rho, i != 0});
    }
  } else {
    const double rise = radius * rng.uniform(0.08, 0.18);
    profile.push_back({radius, height, rise, radius, false});
    profile.push_back({0.0, height + rise, rise, radius, true});
  }
  b_.lathe(centre, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, profile.data(), static_cast<int>(profile.size()), segs, color);

  // Roof edge rail: posts and rails on a polygon just inside the rim.
  const int posts = std::max(4, segs / 4);
  dvec3 prev{};
  for (int k = 0; k <= posts; ++k) {
    double sn = 0.0, cs = 0.0;
    plant::sinCosTurns(static_cast<double>(k) / posts, sn, cs);
    const dvec3 p = centre + dvec3(cs * (radius - 0.15), sn * (radius - 0.15), height);
    if (k > 0) railing(prev, p, false, kRailing);
    prev = p;
  }
  // Ladder up the shell at a random angle.
  if (reach > 0.7) {
    double sn = 0.0, cs = 0.0;
    plant::sinCosTurns(rng.below(16) / 16.0, sn, cs);
    const dvec3 out(cs, sn, 0.0);
    ladder(centre + out * (radius + 0.3), out, height + 1.0);
  }
  // Nozzles: out from the shell, then down.
  const int nozzles = std::min(8, roundCount(r_ * rng.uniform(0.2, 0.6)));
  for (int n = 0; n < nozzles; ++n) {
    double sn = 0.0, cs = 0.0;
    plant::sinCosTurns((rng.below(16) + 0.5) / 16.0, sn, cs);
    const dvec3 out(cs, sn, 0.0);
    const double rad = std::min(0.25, std::max(0.05, radius * 0.04 * rng.uniform(0.6, 1.4)));
    const double z = rng.uniform(0.6, std::max(0.7, std::min(2.5, 0.4 * height)));
    const double len = std::min(rng.uniform(1.0, 2.2), reach - rad - 0.5);
    if (len < 0.4 + 2.0 * rad) continue;
    const dvec3 a = centre + out * (radius - 0.05) + dvec3(0, 0, z);
    const dvec3 bpt = centre + out * (radius + len) + dvec3(0, 0, z);
    const dvec3 c = centre + out * (radius + len) + dvec3(0, 0, rad + 0.1);
    const Rgba8 nozzle_color = pipeColor(rng);
    PipeStyle style = pipeStyle(rad);
    style.cap_start = false;
    plant::pipe(b_, {a, bpt, c}, style, nozzle_color);
  }
}

void PlantLayout::tankCell(const Rect& rect, Rng& rng) {
  const double w = rect.width(), h = rect.height();
  if (w < 6.0 || h < 6.0) return;
  const double pitch = rng.uniform(10.0, 24.0);
  const int kx = std::clamp(roundCount(w / pitch), 1, 3);
  const int ky = std::clamp(roundCount(h / pitch), 1, 3);
  const double sw = w / kx, sh = h / ky;
  const double radius = std::min(13.0, 0.4 * std::min(sw, sh) - 0.3);
  if (std::min(w, h) >= 10.0) {
    // Bund wall around the cell.
    const Rgba8 c = vary(kConcrete, rng, 6);
    const double t = 0.3, hb = 0.9;
    b_.axisBox({rect.x0, rect.y0, 0.0}, {rect.x1, rect.y0 + t, hb}, c);
    b_.axisBox({rect.x0, rect.y1 - t, 0.0}, {rect.x1, rect.y1, hb}, c);
    b_.axisBox({rect.x0, rect.y0 + t, 0.0}, {rect.x0 + t, rect.y1 - t, hb}, c);
    b_.axisBox({rect.x1 - t, rect.y0 + t, 0.0}, {rect.x1, rect.y1 - t, hb}, c);
  }
  if (radius < 1.0) return;
  for (int j = 0; j < ky; ++j) {
    for (int i = 0; i < kx; ++i) {
      const dvec3 centre(rect.x0 + sw * (i + 0.5), rect.y0 + sh * (j + 0.5), 0.0);
      const double rad = radius * rng.uniform(0.75, 1.0);
      const double height = std::clamp(rad * rng.uniform(0.9, 2.2), 3.0, 26.0);
      tank(centre, rad, height, 0.5 * std::min(sw, sh) - rad, rng);
    }
  }
}

// A piece of process equipment standing on a floor at height z inside `area`.
void PlantLayout::equipment(const Rect& area, double z, double max_height, Rng& rng) {
  const int kind = rng.below(20);
  const double room = std::min(area.width(), area.height());
  const double px = rng.uniform(), py = rng.uniform();
  if (kind < 6) {
    // Vertical vessel with elliptical heads.
    const double rad = std::min(0.45 * room * 0.5, rng.uniform(0.35, 1.4));
    const double height = std::min(max_height, rng.uniform(1.5, 5.0) + 2.0 * rad);
    if (rad < 0.2 || height < 1.0 + rad) return;
    const dvec3 c(area.x0 + rad + px * (area.width() - 2 * rad), area.y0 + rad + py * (area.height() - 2 * rad), z);
    const double head = 0.5 * rad;
    const int lat = std::max(2, d_.tank_segments / 16);
    std::vector<ProfilePoint> prof;
    prof.push_back({rad, 0.0, 1.0, 0.0, true});
    prof.push_back({rad, height - head, 1.0, 0.0, true});
    for (int i = 1; i <= lat; ++i) {
      double sn = 0.0, cs = 0.0;
      plant::sinCosTurns(0.25 * i / lat, sn, cs);
      // Ellipse radius rad, half height `head`: point (rad cos, head sin),
      // normal (head cos, rad sin).
      prof.push_back({i == lat ? 0.0 : rad * cs, height - head + head * sn, head * cs, rad * sn, true});
    }
    b_.lathe(c, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, prof.data(), static_cast<int>(prof.size()), d_.tank_segments / 2,
             vary(kVessel, rng, 10));
  } else if (kind < 11) {
    // Horizontal drum or exchanger on two saddles.
    const bool along_x = rng.chance(0.5);
    const double len = std::min(0.85 * (along_x ? area.width() : area.height()), rng.uniform(2.0, 6.0));
    const double rad = std::min({0.45 * (along_x ? area.height() : area.width()) * 0.5, 0.25 * len,
                                 rng.uniform(0.3, 1.0), 0.5 * (max_height - 0.4)});
    if (rad < 0.15 || len < 1.0) return;
    const dvec3 ax = along_x ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
    const dvec3 ux = along_x ? dvec3(0, 1, 0) : dvec3(0, 0, 1);
    const dvec3 vx = glm::cross(ax, ux);
    const double ex = along_x ? area.width() : area.height();
    const double ey = along_x ? area.height() : area.width();
    const double a0 = 0.5 * len + px * (ex - len);
    const double b0 = rad + py * (ey - 2 * rad);
    const dvec3 base = along_x ? dvec3(area.x0 + a0, area.y0 + b0, z) : dvec3(area.x0 + b0, area.y0 + a0, z);
    const dvec3 c = base + dvec3(0, 0, rad + 0.4);
    const double head = 0.4 * rad;
    const int lat = std::max(2, d_.tank_segments / 16);
    std::vector<ProfilePoint> prof;
    for (int i = lat; i >= 1; --i) {
      double sn = 0.0, cs = 0.0;
      plant::sinCosTurns(0.25 * i / lat, sn, cs);
      prof.push_back({i == lat ? 0.0 : rad * cs, -0.5 * len + head - head * sn, head * cs, -rad * sn, true});
    }
    prof.push_back({rad, -0.5 * len + head, 1.0, 0.0, true});
    prof.push_back({rad, 0.5 * len - head, 1.0, 0.0, true});
    for (int i = 1; i <= lat; ++i) {
      double sn = 0.0, cs = 0.0;
      plant::sinCosTurns(0.25 * i / lat, sn, cs);
      prof.push_back({i == lat ? 0.0 : rad * cs, 0.5 * len - head + head * sn, head * cs, rad * sn, true});
    }
    b_.lathe(c, ux, vx, ax, prof.data(), static_cast<int>(prof.size()), d_.tank_segments / 2,
             vary(rng.chance(0.5) ? kVessel : kTankWhite, rng, 10));
    const dvec3 side = along_x ? dvec3(0, 1, 0) : dvec3(1, 0, 0);
    for (double f : {-0.3, 0.3}) {
      const dvec3 p = base + ax * (f * len);
      const dvec3 mid(0.0, 0.0, 0.5 * (rad + 0.4));
      b_.beam(p - side * (0.8 * rad) + mid, p + side * (0.8 * rad) + mid, 0.3, rad + 0.4, kSteelGrey, ax);
    }
  } else if (kind < 16) {
    // Pump: base plate, casing, motor.
    const double lx = std::min(0.8 * room, rng.uniform(1.0, 1.8));
    const double ly = 0.5 * lx;
    if (lx < 0.6 || max_height < 1.0) return;
    const dvec3 c(area.x0 + 0.5 * lx + px * (area.width() - lx), area.y0 + 0.5 * lx + py * (area.height() - lx), z);
    b_.axisBox(c + dvec3(-0.5 * lx, -0.5 * ly, 0.0), c + dvec3(0.5 * lx, 0.5 * ly, 0.15), kSteelGrey);
    const Rgba8 blue = vary(kPump, rng, 12);
    b_.axisBox(c + dvec3(-0.5 * lx + 0.05, -0.35 * ly, 0.15), c + dvec3(-0.1 * lx, 0.35 * ly, 0.75 * ly + 0.15), blue);
    const double mr = 0.22 * ly + 0.05;
    const ProfilePoint motor[6] = {{0.0, 0.0, 0.0, -1.0, true},     {mr, 0.0, 0.0, -1.0, true},
                                   {mr, 0.0, 1.0, 0.0, false},      {mr, 0.5 * lx, 1.0, 0.0, true},
                                   {mr, 0.5 * lx, 0.0, 1.0, false}, {0.0, 0.5 * lx, 0.0, 1.0, true}};
    b_.lathe(c + dvec3(-0.05 * lx, 0.0, 0.2 + mr), {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, motor, 6,
             std::max(8, d_.thin_segments), vary(kMotor, rng, 10));
  } else {
    // Skid: a box with a smaller box on it.
    const double lx = std::min(0.8 * room, rng.uniform(1.2, 3.0));
    const double ly = std::min(0.8 * room, rng.uniform(1.0, 2.5));
    const double lz = std::min(max_height * 0.6, rng.uniform(0.6, 2.0));
    if (lx < 0.5 || ly < 0.5 || lz < 0.3) return;
    const dvec3 lo(area.x0 + px * (area.width() - lx), area.y0 + py * (area.height() - ly), z);
    const Rgba8 c = vary(kWall[rng.below(3)], rng, 14);
    b_.axisBox(lo, lo + dvec3(lx, ly, lz), c);
    b_.axisBox(lo + dvec3(0.2 * lx, 0.2 * ly, lz), lo + dvec3(0.6 * lx, 0.7 * ly, std::min(max_height, lz * 1.4)), c);
  }
}

// A steel process module: columns on a grid, beams and grating floors on one
// to five levels, guard rails, stairs, equipment on every floor, pipes
// between floors.
void PlantLayout::moduleCell(const Rect& rect, Rng& rng) {
  const Rect f{rect.x0 + 0.5, rect.y0 + 0.5, rect.x1 - 0.5, rect.y1 - 0.5};
  const double fw = f.width(), fh = f.height();
  if (fw < 3.0 || fh < 3.0) return;
  const double level_h = rng.uniform(4.0, 5.2);
  const int max_levels = std::clamp(static_cast<int>(std::min(fw, fh) / 2.5), 1, 5);
  const int levels = std::clamp(1 + static_cast<int>(std::floor(r_ * rng.uniform(0.15, 0.5))), 1, max_levels);
  const double top = level_h * levels;
  const int nx = std::max(2, 1 + roundCount(fw / d_.bay_m));
  const int ny = std::max(2, 1 + roundCount(fh / d_.bay_m));
  const Rgba8 steel = vary(rng.chance(0.5) ? kSteelRed : kSteelGrey, rng, 8);
  auto gx = [&](int i) { return f.x0 + 0.15 + (fw - 0.3) * i / (nx - 1); };
  auto gy = [&](int j) { return f.y0 + 0.15 + (fh - 0.3) * j / (ny - 1); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) column({gx(i), gy(j), 0.0}, top + 1.2, 0.3, steel);
  }
  for (int k = 1; k <= levels; ++k) {
    const double z = level_h * k - 0.15;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) b_.beam({gx(i), gy(j), z}, {gx(i + 1), gy(j), z}, 0.22, 0.3, steel);
    }
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j + 1 < ny; ++j) b_.beam({gx(i), gy(j), z}, {gx(i), gy(j + 1), z}, 0.22, 0.3, steel);
    }
    const Rgba8 grating = vary(kGrating, rng, 8);
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        if (rng.chance(0.25)) continue;  // an opening in the floor
        b_.axisBox({gx(i), gy(j), level_h * k}, {gx(i + 1), gy(j + 1), level_h * k + 0.05}, grating);
      }
    }
    const double zr = level_h * k + 0.05;
    const dvec3 c00(gx(0), gy(0), zr), c10(gx(nx - 1), gy(0), zr), c11(gx(nx - 1), gy(ny - 1), zr),
        c01(gx(0), gy(ny - 1), zr);
    railing(c00, c10, false, kRailing);
    railing(c10, c11, false, kRailing);
    railing(c11, c01, false, kRailing);
    railing(c01, c00, false, kRailing);
  }
  // Stairs up the first bay side, zig-zagging from level to level.
  if (fw >= level_h + 1.2) {
    for (int k = 0; k < levels; ++k) {
      const bool forward = k % 2 == 0;
      const double x = forward ? f.x0 + 0.6 : f.x0 + 0.6 + level_h;
      stairs({x, f.y0 + 0.8, level_h * k + (k == 0 ? 0.0 : 0.05)}, {forward ? 1.0 : -1.0, 0.0, 0.0},
             level_h - (k == 0 ? 0.0 : 0.05), steel);
    }
  }
  // Equipment on the ground and on every floor.
  const Rect inner{f.x0 + 0.4, f.y0 + 1.6, f.x1 - 0.4, f.y1 - 0.4};
  if (inner.width() > 1.0 && inner.height() > 1.0) {
    for (int k = 0; k <= levels; ++k) {
      const int count = std::max(k == 0 ? 1 : 0, roundCount(r_ * rng.uniform(0.1, 0.35)));
      const double z = k == 0 ? 0.0 : level_h * k + 0.05;
      const double headroom = k == levels ? 4.0 : level_h - 0.6;
      for (int e = 0; e < count; ++e) equipment(inner, z, headroom, rng);
    }
    // A tall column through the floors, sometimes.
    if (rng.chance(0.2)) {
      const double rad = std::min(1.2, 0.2 * std::min(inner.width(), inner.height()));
      const double height = std::min(34.0, top + rng.uniform(2.0, 8.0));
      const double ux = rng.uniform(), uy = rng.uniform();  // drawn in a fixed order
      const dvec3 c(inner.x0 + rad + ux * (inner.width() - 2 * rad), inner.y0 + rad + uy * (inner.height() - 2 * rad),
                    0.0);
      const int pieces = std::max(1, static_cast<int>(std::ceil(height / d_.max_piece_m)));
      std::vector<ProfilePoint> prof;
      for (int i = 0; i <= pieces; ++i) prof.push_back({rad, height * i / pieces, 1.0, 0.0, true});
      prof.push_back({rad, height, 0.3, 1.0, false});
      prof.push_back({0.0, height + 0.3 * rad, 0.3, 1.0, true});
      if (rad > 0.25) {
        b_.lathe(c, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, prof.data(), static_cast<int>(prof.size()), d_.tank_segments / 2,
                 vary(kVessel, rng, 8));
      }
    }
    // Pipes: up from a floor, across, along, down to another floor.
    const int pipes = roundCount(r_ * rng.uniform(0.3, 1.0));
    for (int p = 0; p < pipes; ++p) {
      const double rad = std::min(0.2, pipeRadius(rng));
      const Rgba8 color = pipeColor(rng);
      const int ka = rng.below(levels + 1), kb = rng.below(levels + 1);
      const double ax = inner.x0 + rad + rng.uniform() * (inner.width() - 2 * rad);
      const double ay = inner.y0 + rad + rng.uniform() * (inner.height() - 2 * rad);
      double bx = inner.x0 + rad + rng.uniform() * (inner.width() - 2 * rad);
      const double by_drawn = inner.y0 + rad + rng.uniform() * (inner.height() - 2 * rad);
      double by = by_drawn;
      // A leg shorter than two bend radii would fold the bend: drop it, and
      // keep at least one horizontal leg (a pipe never turns straight back).
      const double min_leg = 4.0 * rad + 0.2;
      if (std::fabs(bx - ax) < min_leg) bx = ax;
      if (std::fabs(by - ay) < min_leg) by = ay;
      if (bx == ax && by == ay) bx = ax + (ax < 0.5 * (inner.x0 + inner.x1) ? min_leg : -min_leg);
      const double za = (ka == 0 ? 0.0 : level_h * ka + 0.05) + rad + 0.3;
      const double zb = (kb == 0 ? 0.0 : level_h * kb + 0.05) + rad + 0.3;
      // Route just below the floor above the higher end (or above the top).
      const int kr = std::max(ka, kb);
      const double zr = kr == levels ? top + 0.8 + rad : level_h * (kr + 1) - 0.5 - rad - rng.uniform(0.0, 1.2);
      PipeStyle style = pipeStyle(rad);
      plant::pipe(b_, {{ax, ay, za}, {ax, ay, zr}, {bx, ay, zr}, {bx, by, zr}, {bx, by, zb}}, style, color);
    }
  }
}

// A building: walls, roof slab with parapet, windows, doors, roof units.
void PlantLayout::buildingCell(const Rect& rect, Rng& rng) {
  const double cw = rect.width() - 1.0, ch = rect.height() - 1.0;
  if (cw < 3.0 || ch < 3.0) return;
  const double bw = cw * rng.uniform(0.6, 0.95), bh = ch * rng.uniform(0.6, 0.95);
  const double x0 = rect.x0 + 0.5 + rng.uniform() * (cw - bw), y0 = rect.y0 + 0.5 + rng.uniform() * (ch - bh);
  const double height = rng.uniform(4.0, 11.0);
  const Rgba8 wall = vary(kWall[rng.below(3)], rng, 8);
  b_.axisBox({x0, y0, 0.0}, {x0 + bw, y0 + bh, height}, wall);
  b_.axisBox({x0 - 0.1, y0 - 0.1, height}, {x0 + bw + 0.1, y0 + bh + 0.1, height + 0.25}, kRoof);
  const double ph = height + 0.8;
  b_.axisBox({x0 - 0.1, y0 - 0.1, height + 0.25}, {x0 + bw + 0.1, y0 + 0.1, ph}, wall);
  b_.axisBox({x0 - 0.1, y0 + bh - 0.1, height + 0.25}, {x0 + bw + 0.1, y0 + bh + 0.1, ph}, wall);
  b_.axisBox({x0 - 0.1, y0 + 0.1, height + 0.25}, {x0 + 0.1, y0 + bh - 0.1, ph}, wall);
  b_.axisBox({x0 + bw - 0.1, y0 + 0.1, height + 0.25}, {x0 + bw + 0.1, y0 + bh - 0.1, ph}, wall);
  // Windows on the long walls, one row per storey.
  const int storeys = std::max(1, static_cast<int>(height / 3.5));
  const int per_row = std::min(static_cast<int>(bw / 2.5), roundCount(r_ * rng.uniform(0.5, 1.5)));
  for (int s = 0; s < storeys; ++s) {
    const double z = 1.0 + 3.5 * s;
    for (int k = 0; k < per_row; ++k) {
      const double x = x0 + bw * (k + 0.5) / per_row;
      b_.axisBox({x - 0.6, y0 - 0.05, z}, {x + 0.6, y0, z + 1.2}, kWindow);
      b_.axisBox({x - 0.6, y0 + bh, z}, {x + 0.6, y0 + bh + 0.05, z + 1.2}, kWindow);
    }
  }
  b_.axisBox({x0 + 0.3 * bw - 0.7, y0 - 0.06, 0.0}, {x0 + 0.3 * bw + 0.7, y0, 2.6}, kSteelGrey);
  // Roof units with a fan on top.
  const int units = roundCount(r_ * rng.uniform(0.1, 0.5));
  for (int u = 0; u < units; ++u) {
    const double lx = std::min(0.4 * bw, rng.uniform(1.0, 2.5)), ly = std::min(0.4 * bh, rng.uniform(1.0, 2.0));
    const double ux = x0 + 0.3 + rng.uniform() * (bw - lx - 0.6), uy = y0 + 0.3 + rng.uniform() * (bh - ly - 0.6);
    const double uh = rng.uniform(0.8, 1.6);
    b_.axisBox({ux, uy, height + 0.25}, {ux + lx, uy + ly, height + 0.25 + uh}, vary(kGalvanized, rng, 10));
    const double fr = 0.4 * std::min(lx, ly);
    const ProfilePoint fan[4] = {{fr, 0.0, 1.0, 0.0, true},
                                 {fr, 0.25, 1.0, 0.0, true},
                                 {fr, 0.25, 0.0, 1.0, false},
                                 {0.0, 0.25, 0.0, 1.0, true}};
    b_.lathe({ux + 0.5 * lx, uy + 0.5 * ly, height + 0.25 + uh}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, fan, 4,
             d_.thin_segments, kSteelGrey);
  }
  // Pipes down the wall into the ground.
  const int wall_pipes = roundCount(r_ * rng.uniform(0.0, 0.3));
  for (int p = 0; p < wall_pipes; ++p) {
    const double rad = 0.06 + 0.04 * rng.uniform();
    const double x = x0 + 0.5 + rng.uniform() * (bw - 1.0);
    PipeStyle style = pipeStyle(rad);
    style.cap_end = false;
    plant::pipe(b_, {{x, y0 + 0.2, height - 0.3}, {x, y0 - rad - 0.05, height - 0.3}, {x, y0 - rad - 0.05, 0.1}}, style,
                pipeColor(rng));
  }
}

// A stack (flare or chimney) with two ring platforms and a ladder.
void PlantLayout::stackCell(const Rect& rect, Rng& rng) {
  const double room = std::min(rect.width(), rect.height());
  const double rad = std::min(0.12 * room, rng.uniform(0.6, 1.4));
  if (rad < 0.3) return;
  const double height = rng.uniform(24.0, 37.0);
  const dvec3 c(0.5 * (rect.x0 + rect.x1), 0.5 * (rect.y0 + rect.y1), 0.0);
  const int pieces = std::max(1, static_cast<int>(std::ceil(height / d_.max_piece_m)));
  std::vector<ProfilePoint> prof;
  for (int i = 0; i <= pieces; ++i) prof.push_back({rad, height * i / pieces, 1.0, 0.0, true});
  prof.push_back({rad, height, 0.0, 1.0, false});
  prof.push_back({0.0, height, 0.0, 1.0, true});
  const Rgba8 color = rng.chance(0.5) ? vary(kTankGrey, rng, 8) : vary(kPipeColors[1], rng, 8);
  b_.lathe(c, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, prof.data(), static_cast<int>(prof.size()), d_.tank_segments, color);
  b_.axisBox(c + dvec3(-1.6 * rad, -1.6 * rad, 0.0), c + dvec3(1.6 * rad, 1.6 * rad, 0.6), kConcrete);
  for (double z : {0.6 * height, height - 2.0}) {
    const double ro = rad + 1.2;
    const ProfilePoint deck[6] = {{rad, z - 0.1, 0.0, -1.0, true}, {ro, z - 0.1, 0.0, -1.0, true},
                                  {ro, z - 0.1, 1.0, 0.0, false},  {ro, z, 1.0, 0.0, true},
                                  {ro, z, 0.0, 1.0, false},        {rad, z, 0.0, 1.0, true}};
    b_.lathe(c, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, deck, 6, d_.tank_segments, kGrating);
    const int posts = std::max(6, d_.tank_segments / 4);
    dvec3 prev{};
    for (int k = 0; k <= posts; ++k) {
      double sn = 0.0, cs = 0.0;
      plant::sinCosTurns(static_cast<double>(k) / posts, sn, cs);
      const dvec3 p = c + dvec3(cs * (ro - 0.05), sn * (ro - 0.05), z);
      if (k > 0) railing(prev, p, false, kRailing);
      prev = p;
    }
  }
  ladder(c + dvec3(rad + 0.3, 0.0, 0.0), {1.0, 0.0, 0.0}, height - 2.0);
}

void PlantLayout::cell(const Plot& plot, const Rect& rect, int index) {
  Rng rng = stream(30, plot.iy * 4 + plot.ix, index);
  if (!present(rng)) return;
  const double pick = rng.uniform();
  switch (plot.kind) {
    case PlotKind::kTankFarm:
      if (pick < 0.85) {
        tankCell(rect, rng);
      } else {
        moduleCell(rect, rng);
      }
      break;
    case PlotKind::kProcess:
      if (pick < 0.82) {
        moduleCell(rect, rng);
      } else if (pick < 0.97) {
        tankCell(rect, rng);
      } else {
        stackCell(rect, rng);
      }
      break;
    case PlotKind::kUtility:
      if (pick < 0.55) {
        buildingCell(rect, rng);
      } else if (pick < 0.95) {
        moduleCell(rect, rng);
      } else {
        stackCell(rect, rng);
      }
      break;
  }
}

void PlantLayout::prepare() {
  layoutPlots();
  units_.clear();
  units_.push_back({Unit::kGround});
  for (std::size_t p = 0; p < plots_.size(); ++p) {
    const Plot& plot = plots_[p];
    units_.push_back({Unit::kRacks, static_cast<int>(p)});
    const Rect& in = plot.interior;
    // Tank farms keep big cells: storage tanks do not shrink with the budget.
    const double pitch = plot.kind == PlotKind::kTankFarm ? std::max(d_.cell_m, 16.0) : d_.cell_m;
    const int nx = std::max(1, roundCount(in.width() / pitch));
    const int ny = std::max(1, roundCount(in.height() / pitch));
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) units_.push_back({Unit::kCell, static_cast<int>(p), i, j, nx, ny});
    }
  }
  units_.push_back({Unit::kBridges});
}

void PlantLayout::buildUnit(std::size_t u) {
  const Unit& unit = units_[u];
  switch (unit.kind) {
    case Unit::kGround:
      ground();
      break;
    case Unit::kRacks: {
      const Plot& plot = plots_[static_cast<std::size_t>(unit.plot)];
      for (int side = 0; side < 4; ++side) {
        if (plot.strip[side]) rackStrip(plot, side);
      }
      break;
    }
    case Unit::kCell: {
      const Plot& plot = plots_[static_cast<std::size_t>(unit.plot)];
      const Rect& in = plot.interior;
      const int i = unit.i, j = unit.j, nx = unit.nx, ny = unit.ny;
      const Rect rect{in.x0 + in.width() * i / nx, in.y0 + in.height() * j / ny, in.x0 + in.width() * (i + 1) / nx,
                      in.y0 + in.height() * (j + 1) / ny};
      const Rect inset{rect.x0 + 0.4, rect.y0 + 0.4, rect.x1 - 0.4, rect.y1 - 0.4};
      cell(plot, inset, j * nx + i);
      break;
    }
    case Unit::kBridges:
      bridges();
      break;
  }
}

void PlantLayout::build() {
  prepare();
  for (std::size_t u = 0; u < units_.size(); ++u) buildUnit(u);
}

// Small items that bring the count to the target exactly: valve posts (short
// capped pipes), junction boxes, and last floor plates (2 triangles).
void PlantLayout::fill(std::uint64_t triangles) {
  Rng rng = stream(40);
  const int segs = d_.thin_segments;
  const std::uint64_t post_tris = 3ull * segs;
  std::uint64_t left = triangles;
  auto spot = [&](double margin) {
    const Plot& p = plots_[rng.below(static_cast<int>(plots_.size()))];
    const Rect& a = p.interior;
    const double ux = rng.uniform(), uy = rng.uniform();
    return dvec3(a.x0 + margin + ux * (a.width() - 2 * margin), a.y0 + margin + uy * (a.height() - 2 * margin), 0.0);
  };
  while (left >= post_tris + 12) {
    const dvec3 p = spot(0.5);
    const double rad = rng.uniform(0.05, 0.1);
    PipeStyle style = pipeStyle(std::min(rad, kThinPipe - 0.01));
    style.segments = segs;
    style.flanges = false;
    style.cap_start = false;
    const std::uint64_t before = b_.triangles();
    const double height = rng.uniform(0.6, 1.2);
    const Rgba8 color = pipeColor(rng);
    plant::pipe(b_, {p, p + dvec3(0.0, 0.0, height)}, style, color);
    assert(b_.triangles() - before == post_tris);
    (void)before;
    left -= post_tris;
  }
  while (left >= 12) {
    const dvec3 p = spot(0.5);
    const double w = rng.uniform(0.3, 0.6), h = rng.uniform(0.4, 1.0);
    b_.axisBox(p, p + dvec3(w, 0.3, h), vary(kGalvanized, rng, 12));
    left -= 12;
  }
  while (left >= 2) {
    const dvec3 p = spot(0.5);
    b_.groundGrid(p.x, p.y, p.x + 0.5, p.y + 0.5, 0.01, 1, 1, kSteelGrey);
    left -= 2;
  }
}

// ---- [BUDGET] ---------------------------------------------------------------

// What the budget solve decides: the emission passes depend on nothing else.
struct PlantPlan {
  Detail detail;
  double richness;
  std::uint64_t filler;  // triangles of small items after the main build
};

std::uint64_t countMain(const Detail& detail, double richness, std::uint64_t seed) {
  MeshBuilder counter(nullptr);
  PlantLayout layout(counter, detail, richness, seed);
  layout.build();
  return counter.triangles();
}

}  // namespace

Box3 plantSiteBounds() {
  Box3 box;
  box.min = {-kSiteHalf, -kSiteHalf, 0.0};
  box.max = {kSiteHalf, kSiteHalf, kSiteTop};
  return box;
}

static PlantPlan planPlant(const PlantOptions& options) {
  const std::uint64_t target = options.target_triangles;
  const Detail detail = detailFor(target);
  const double goal = static_cast<double>(target);

  // Richness: the count grows almost linearly with it. Find the largest
  // count at or below the target by secant steps from a bracket.
  double lo_r = 0.0;
  std::uint64_t lo_t = countMain(detail, lo_r, options.seed);
  double best_r = lo_r;
  std::uint64_t best_t = lo_t;
  if (lo_t < target) {
    // Bracket: extrapolate linearly from the last two counts (with some
    // overshoot), at most kMaxRichness so a saturated count cannot hang.
    constexpr double kMaxRichness = 1.0e5;
    double hi_r = 1.0;
    std::uint64_t hi_t = countMain(detail, hi_r, options.seed);
    for (int i = 0; i < 12 && hi_t <= target && hi_r < kMaxRichness; ++i) {
      const double slope = (static_cast<double>(hi_t) - static_cast<double>(lo_t)) / (hi_r - lo_r);
      double next = slope > 0.0 ? hi_r + 1.2 * (goal - static_cast<double>(hi_t)) / slope : 2.0 * hi_r;
      next = std::clamp(next, 1.25 * hi_r, std::min(8.0 * hi_r, kMaxRichness));
      lo_r = hi_r;
      lo_t = hi_t;
      hi_r = next;
      hi_t = countMain(detail, hi_r, options.seed);
    }
    best_r = lo_r;
    best_t = lo_t;
    const double aim = goal * 0.995;
    for (int i = 0; i < 16 && hi_t > target; ++i) {
      if (static_cast<double>(best_t) >= goal * 0.985) break;
      // Secant step towards `aim`, kept inside the bracket.
      const double span = static_cast<double>(hi_t) - static_cast<double>(lo_t);
      double r = span > 0.0 ? lo_r + (hi_r - lo_r) * (aim - static_cast<double>(lo_t)) / span : 0.5 * (lo_r + hi_r);
      const double margin = 0.02 * (hi_r - lo_r);
      r = std::clamp(r, lo_r + margin, hi_r - margin);
      const std::uint64_t t = countMain(detail, r, options.seed);
      if (t <= target) {
        lo_r = r;
        lo_t = t;
        if (t > best_t) {
          best_r = r;
          best_t = t;
        }
      } else {
        hi_r = r;
        hi_t = t;
      }
    }
  }

  PlantPlan plan{detail, best_r, best_t < target ? target - best_t : 0};
  return plan;
}

Mesh generatePlant(const PlantOptions& options) {
  const PlantPlan plan = planPlant(options);
  const Detail& detail = plan.detail;
  const double best_r = plan.richness;
  const std::uint64_t filler = plan.filler;
  // Emit: one counting pass of everything for exact reservations, then the
  // real pass.
  MeshBuilder counter(nullptr);
  {
    PlantLayout layout(counter, detail, best_r, options.seed);
    layout.build();
    layout.fill(filler);
  }
  Mesh mesh;
  mesh.positions.reserve(counter.vertices());
  mesh.normals.reserve(counter.vertices());
  mesh.colors.reserve(counter.vertices());
  mesh.indices.reserve(counter.triangles() * 3);
  MeshBuilder builder(&mesh);
  PlantLayout layout(builder, detail, best_r, options.seed);
  layout.build();
  layout.fill(filler);
  assert(builder.triangles() == counter.triangles() && mesh.triangleCount() == counter.triangles());
  assert(mesh.vertexCount() == counter.vertices());
  return mesh;
}

}  // namespace tessera

namespace tessera {

struct PlantStream::Impl {
  PlantPlan plan;
  Mesh scratch;  // the builder writes here; moved out unit by unit
  MeshBuilder builder{&scratch};
  PlantLayout layout;
  std::size_t next = 0;  // next unit; unitCount() is the filler
  std::uint64_t total = 0;
  Impl(const PlantOptions& options, const PlantPlan& p)
      : plan(p), layout(builder, plan.detail, plan.richness, options.seed) {}
};

PlantStream::PlantStream(const PlantOptions& options) {
  const PlantPlan plan = planPlant(options);
  impl_ = std::make_unique<Impl>(options, plan);
  MeshBuilder counter(nullptr);
  PlantLayout layout(counter, plan.detail, plan.richness, options.seed);
  layout.build();
  layout.fill(plan.filler);
  impl_->total = counter.triangles();
  impl_->layout.prepare();
}

PlantStream::~PlantStream() = default;

std::uint64_t PlantStream::totalTriangles() const { return impl_->total; }

bool PlantStream::nextUnit(Mesh& unit) {
  Impl& s = *impl_;
  if (s.next > s.layout.unitCount()) return false;
  s.scratch.positions.clear();
  s.scratch.normals.clear();
  s.scratch.colors.clear();
  s.scratch.indices.clear();
  const std::uint64_t base = s.builder.vertices();
  if (s.next < s.layout.unitCount()) {
    s.layout.buildUnit(s.next);
  } else {
    s.layout.fill(s.plan.filler);
  }
  ++s.next;
  // The builder numbers vertices across the whole plant: make them local.
  for (std::uint32_t& i : s.scratch.indices) i = static_cast<std::uint32_t>(i - base);
  std::swap(unit, s.scratch);
  return true;
}

}  // namespace tessera
