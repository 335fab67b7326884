// Primitives of the procedural plant with exact, precomputable counts, plus
// the deterministic arithmetic they rest on: xoshiro256** (Blackman & Vigna
// 2018) and a Taylor-polynomial sine/cosine. Cost: O(emitted vertices).
#include "input/plant_builder.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

#include <glm/geometric.hpp>

namespace tessera::plant {

// ---- Deterministic numbers ------------------------------------------------

namespace {

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

Rng::Rng(std::uint64_t seed) {
  std::uint64_t state = seed;
  for (std::uint64_t& word : s_) word = splitmix64(state);
}

std::uint64_t Rng::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

int Rng::below(int n) {
  assert(n > 0);
  return static_cast<int>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
}

std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t salt) {
  std::uint64_t state = seed ^ (salt * 0xd1b54a32d192ed03ull);
  splitmix64(state);
  return splitmix64(state);
}

void sinCosTurns(double turns, double& s, double& c) {
  const double t = turns - std::floor(turns);  // [0, 1)
  const double q = t * 4.0;                    // quarter turns, exact
  const double k = std::floor(q + 0.5);
  const double a = (q - k) * 1.5707963267948966;  // [-pi/4, pi/4]
  const double x2 = a * a;
  // Taylor series of sin(a)/a and cos(a) in a^2, to a^16, by Horner's rule.
  constexpr double kSin[] = {1.0,
                             -1.0 / 6.0,
                             1.0 / 120.0,
                             -1.0 / 5040.0,
                             1.0 / 362880.0,
                             -1.0 / 39916800.0,
                             1.0 / 6227020800.0,
                             -1.0 / 1307674368000.0,
                             1.0 / 355687428096000.0};
  constexpr double kCos[] = {1.0,
                             -0.5,
                             1.0 / 24.0,
                             -1.0 / 720.0,
                             1.0 / 40320.0,
                             -1.0 / 3628800.0,
                             1.0 / 479001600.0,
                             -1.0 / 87178291200.0,
                             1.0 / 20922789888000.0};
  const auto series = [x2](const double(&terms)[9]) {
    double r = terms[8];
    for (int i = 7; i >= 0; --i) r = terms[i] + x2 * r;
    return r;
  };
  const double sa = a * series(kSin);
  const double ca = series(kCos);
  switch (static_cast<int>(k) & 3) {
    case 0:
      s = sa;
      c = ca;
      break;
    case 1:
      s = ca;
      c = -sa;
      break;
    case 2:
      s = -sa;
      c = -ca;
      break;
    default:
      s = -ca;
      c = sa;
      break;
  }
}

glm::dvec3 unit(const glm::dvec3& v) {
  const double len = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  return len > 0.0 ? v / len : glm::dvec3(0.0, 0.0, 1.0);
}

// ---- Mesh builder ---------------------------------------------------------

namespace {

// cos and sin of 2 pi k / n for k < n, per n, computed once.
const std::vector<std::pair<double, double>>& circle(int n) {
  static thread_local std::vector<std::vector<std::pair<double, double>>> cache;
  assert(n >= 3 && n <= 1024);
  if (cache.size() <= static_cast<std::size_t>(n)) cache.resize(n + 1);
  std::vector<std::pair<double, double>>& table = cache[n];
  if (table.empty()) {
    table.resize(n);
    for (int k = 0; k < n; ++k) {
      double s = 0.0, c = 0.0;
      sinCosTurns(static_cast<double>(k) / n, s, c);
      table[k] = {c, s};
    }
  }
  return table;
}

}  // namespace

void MeshBuilder::reserveCheck(std::uint64_t add_vertices) {
  assert(vertices_ + add_vertices < 0xffffffffull && "plant too large for 32-bit indices");
  (void)add_vertices;
}

void MeshBuilder::vertex(const glm::dvec3& p, const glm::dvec3& n, Rgba8 color) {
  out_->positions.push_back(p);
  out_->normals.emplace_back(static_cast<float>(n.x), static_cast<float>(n.y), static_cast<float>(n.z));
  out_->colors.push_back(color);
}

void MeshBuilder::triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  out_->indices.push_back(a);
  out_->indices.push_back(b);
  out_->indices.push_back(c);
}

void MeshBuilder::box(const glm::dvec3& corner, const glm::dvec3& e0, const glm::dvec3& e1, const glm::dvec3& e2,
                      Rgba8 color) {
  reserveCheck(24);
  if (!counting()) {
    glm::dvec3 p[8];
    for (int i = 0; i < 8; ++i) {
      p[i] = corner + static_cast<double>(i & 1) * e0 + static_cast<double>((i >> 1) & 1) * e1 +
             static_cast<double>((i >> 2) & 1) * e2;
    }
    // Corner quads, counter-clockwise seen from outside.
    static constexpr int kFaces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                         {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    for (const auto& f : kFaces) {
      const glm::dvec3 n = unit(glm::cross(p[f[1]] - p[f[0]], p[f[2]] - p[f[0]]));
      const std::uint32_t base = static_cast<std::uint32_t>(vertices_);
      for (int k = 0; k < 4; ++k) vertex(p[f[k]], n, color);
      triangle(base, base + 1, base + 2);
      triangle(base, base + 2, base + 3);
      vertices_ += 4;
    }
    triangles_ += 12;
    return;
  }
  vertices_ += 24;
  triangles_ += 12;
}

void MeshBuilder::beam(const glm::dvec3& a, const glm::dvec3& b, double w, double h, Rgba8 color,
                       const glm::dvec3& up_hint) {
  const glm::dvec3 d = b - a;
  const glm::dvec3 x = unit(d);
  glm::dvec3 side = glm::cross(up_hint, x);
  if (glm::dot(side, side) < 1e-12) side = glm::cross(glm::dvec3(1.0, 0.0, 0.0), x);
  if (glm::dot(side, side) < 1e-12) side = glm::cross(glm::dvec3(0.0, 1.0, 0.0), x);
  const glm::dvec3 y = unit(side);
  const glm::dvec3 z = glm::cross(x, y);
  box(a - y * (0.5 * w) - z * (0.5 * h), d, y * w, z * h, color);
}

void MeshBuilder::groundGrid(double x0, double y0, double x1, double y1, double z, int nx, int ny, Rgba8 color) {
  const std::uint64_t nv = static_cast<std::uint64_t>(nx + 1) * (ny + 1);
  reserveCheck(nv);
  if (!counting()) {
    const std::uint32_t base = static_cast<std::uint32_t>(vertices_);
    const glm::dvec3 up(0.0, 0.0, 1.0);
    for (int j = 0; j <= ny; ++j) {
      const double y = j == ny ? y1 : y0 + (y1 - y0) * j / ny;
      for (int i = 0; i <= nx; ++i) {
        const double x = i == nx ? x1 : x0 + (x1 - x0) * i / nx;
        vertex({x, y, z}, up, color);
      }
    }
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const std::uint32_t a = base + j * (nx + 1) + i;
        const std::uint32_t c = a + nx + 1;
        triangle(a, a + 1, c + 1);
        triangle(a, c + 1, c);
      }
    }
  }
  vertices_ += nv;
  triangles_ += 2ull * nx * ny;
}

void MeshBuilder::lathe(const glm::dvec3& origin, const glm::dvec3& u, const glm::dvec3& v, const glm::dvec3& w,
                        const ProfilePoint* profile, int n, int segments, Rgba8 color) {
  std::uint64_t tris = 0;
  for (int i = 1; i < n; ++i) {
    if (!profile[i].join) continue;
    const bool apex0 = profile[i - 1].radius <= 0.0, apex1 = profile[i].radius <= 0.0;
    assert(!(apex0 && apex1));
    tris += (apex0 || apex1) ? segments : 2ull * segments;
  }
  const std::uint64_t nv = static_cast<std::uint64_t>(n) * segments;
  reserveCheck(nv);
  if (!counting()) {
    const auto& table = circle(segments);
    const std::uint32_t base = static_cast<std::uint32_t>(vertices_);
    for (int i = 0; i < n; ++i) {
      const ProfilePoint& pt = profile[i];
      for (int k = 0; k < segments; ++k) {
        const glm::dvec3 radial = table[k].first * u + table[k].second * v;
        vertex(origin + pt.height * w + pt.radius * radial, unit(pt.normal_radial * radial + pt.normal_axial * w),
               color);
      }
    }
    for (int i = 1; i < n; ++i) {
      if (!profile[i].join) continue;
      const bool apex0 = profile[i - 1].radius <= 0.0, apex1 = profile[i].radius <= 0.0;
      const std::uint32_t r0 = base + (i - 1) * segments, r1 = base + i * segments;
      for (int k = 0; k < segments; ++k) {
        const int k1 = k + 1 == segments ? 0 : k + 1;
        const std::uint32_t a = r0 + k, b = r0 + k1, c = r1 + k, d = r1 + k1;
        if (!apex0) triangle(a, b, d);
        if (!apex1) triangle(a, d, c);
      }
    }
  }
  vertices_ += nv;
  triangles_ += tris;
}

void MeshBuilder::countTube(std::size_t rings, int segments, bool cap_start, bool cap_end) {
  const std::uint64_t caps = (cap_start ? 1 : 0) + (cap_end ? 1 : 0);
  const std::uint64_t nv = rings * segments + caps * (segments + 1);
  reserveCheck(nv);
  vertices_ += nv;
  triangles_ += 2ull * segments * (rings - 1) + caps * segments;
}

void MeshBuilder::tube(const std::vector<Ring>& rings, double radius, int segments, Rgba8 color, bool cap_start,
                       bool cap_end) {
  assert(rings.size() >= 2);
  if (counting()) {
    countTube(rings.size(), segments, cap_start, cap_end);
    return;
  }
  const auto& table = circle(segments);
  const std::uint32_t base = static_cast<std::uint32_t>(vertices_);
  for (const Ring& ring : rings) {
    for (int k = 0; k < segments; ++k) {
      const glm::dvec3 radial = table[k].first * ring.u + table[k].second * ring.v;
      vertex(ring.center + radius * radial, radial, color);
    }
  }
  for (std::size_t i = 1; i < rings.size(); ++i) {
    const std::uint32_t r0 = base + static_cast<std::uint32_t>((i - 1) * segments);
    const std::uint32_t r1 = r0 + segments;
    for (int k = 0; k < segments; ++k) {
      const int k1 = k + 1 == segments ? 0 : k + 1;
      triangle(r0 + k, r0 + k1, r1 + k1);
      triangle(r0 + k, r1 + k1, r1 + k);
    }
  }
  std::uint32_t next = base + static_cast<std::uint32_t>(rings.size() * segments);
  auto cap = [&](const Ring& ring, bool at_start) {
    const glm::dvec3 n = at_start ? -glm::cross(ring.u, ring.v) : glm::cross(ring.u, ring.v);
    vertex(ring.center, n, color);
    for (int k = 0; k < segments; ++k) {
      vertex(ring.center + radius * (table[k].first * ring.u + table[k].second * ring.v), n, color);
    }
    for (int k = 0; k < segments; ++k) {
      const std::uint32_t a = next + 1 + k;
      const std::uint32_t b = next + 1 + (k + 1 == segments ? 0 : k + 1);
      if (at_start) {
        triangle(next, b, a);
      } else {
        triangle(next, a, b);
      }
    }
    next += segments + 1;
  };
  if (cap_start) cap(rings.front(), true);
  if (cap_end) cap(rings.back(), false);
  vertices_ = base;  // the emitted vertices, counted once more the same way
  countTube(rings.size(), segments, cap_start, cap_end);
  assert(vertices_ == next);
}

// ---- Pipes ----------------------------------------------------------------

namespace {

struct Leg {
  glm::dvec3 start, dir;
  double length;
  double trim_start = 0.0, trim_end = 0.0;  // bend radii at its ends
  int pieces = 0;                           // of the straight part
};

// Legs of the polyline with zero-length legs removed and straight-on legs
// merged, their bend radii and piece counts. Both the counting and the
// emitting pass call this, so they agree.
std::vector<Leg> planLegs(const std::vector<glm::dvec3>& points, const PipeStyle& style) {
  std::vector<Leg> legs;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const glm::dvec3 d = points[i] - points[i - 1];
    const double len = std::sqrt(glm::dot(d, d));
    if (len < 1e-9) continue;
    const glm::dvec3 dir = d / len;
    if (!legs.empty() && glm::dot(legs.back().dir, dir) > 1.0 - 1e-12) {
      legs.back().length += len;
      continue;
    }
    legs.push_back(Leg{points[i - 1], dir, len});
  }
  for (std::size_t i = 1; i < legs.size(); ++i) {
    // A leg with bends at both ends offers half its length to each.
    const double before = legs[i - 1].length * (i - 1 > 0 ? 0.5 : 0.999);
    const double after = legs[i].length * (i + 1 < legs.size() ? 0.5 : 0.999);
    const double r = std::min({style.bend_radius, before, after});
    legs[i - 1].trim_end = r;
    legs[i].trim_start = r;
  }
  for (Leg& leg : legs) {
    const double straight = leg.length - leg.trim_start - leg.trim_end;
    leg.pieces = straight > 1e-6 ? std::max(1, static_cast<int>(std::ceil(straight / style.max_piece_m - 1e-9))) : 0;
  }
  return legs;
}

glm::dvec3 rotateAbout(const glm::dvec3& x, const glm::dvec3& n, double s, double c) {
  return x * c + glm::cross(n, x) * s + n * (glm::dot(n, x) * (1.0 - c));
}

void flange(MeshBuilder& builder, const Ring& ring, const PipeStyle& style, Rgba8 color) {
  const double r = style.radius;
  const double rf = r * 1.6;
  const double t = std::max(0.03, 0.3 * r);
  const ProfilePoint profile[6] = {
      {r, -0.5 * t, 0.0, -1.0, false}, {rf, -0.5 * t, 0.0, -1.0, true}, {rf, -0.5 * t, 1.0, 0.0, false},
      {rf, 0.5 * t, 1.0, 0.0, true},   {rf, 0.5 * t, 0.0, 1.0, false},  {r, 0.5 * t, 0.0, 1.0, true},
  };
  builder.lathe(ring.center, ring.u, ring.v, glm::cross(ring.u, ring.v), profile, 6, style.segments, color);
}

}  // namespace

void pipe(MeshBuilder& builder, const std::vector<glm::dvec3>& points, const PipeStyle& style, Rgba8 color) {
  const std::vector<Leg> legs = planLegs(points, style);
  if (legs.empty()) return;
  for (std::size_t i = 1; i < legs.size(); ++i) {
    assert(std::fabs(glm::dot(legs[i - 1].dir, legs[i].dir)) < 1e-6 && "pipe bends must be 90 degrees");
  }
  std::size_t ring_count = 1 + (legs.size() - 1) * style.bend_pieces;
  std::size_t flange_count = 0;
  for (const Leg& leg : legs) {
    ring_count += leg.pieces;
    if (style.flanges && leg.pieces > 0) flange_count += 2;
  }
  if (builder.counting()) {
    builder.countTube(ring_count, style.segments, style.cap_start, style.cap_end);
    for (std::size_t f = 0; f < flange_count; ++f) flange(builder, Ring{}, style, color);
    return;
  }

  std::vector<Ring> rings;
  std::vector<Ring> flanges;
  rings.reserve(ring_count);
  const glm::dvec3 d0 = legs[0].dir;
  const glm::dvec3 helper = std::fabs(d0.z) < 0.9 ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(1.0, 0.0, 0.0);
  glm::dvec3 u = unit(glm::cross(helper, d0));
  glm::dvec3 v = glm::cross(d0, u);
  rings.push_back(Ring{legs[0].start, u, v});
  const auto& bend_table = [&]() {
    std::vector<std::pair<double, double>> t(style.bend_pieces + 1);
    for (int k = 0; k <= style.bend_pieces; ++k) {
      sinCosTurns(0.25 * k / style.bend_pieces, t[k].second, t[k].first);
    }
    return t;
  }();
  for (std::size_t i = 0; i < legs.size(); ++i) {
    const Leg& leg = legs[i];
    const glm::dvec3 from = leg.start + leg.dir * leg.trim_start;
    const double straight = leg.length - leg.trim_start - leg.trim_end;
    if (leg.pieces > 0) {
      if (style.flanges) flanges.push_back(Ring{from, u, v});
      for (int k = 1; k <= leg.pieces; ++k) {
        const double s = k == leg.pieces ? straight : straight * k / leg.pieces;
        rings.push_back(Ring{from + leg.dir * s, u, v});
      }
      if (style.flanges) flanges.push_back(rings.back());
    }
    if (i + 1 == legs.size()) break;
    // Quarter-circle bend at the corner between this leg and the next.
    const glm::dvec3& d1 = leg.dir;
    const glm::dvec3& d2 = legs[i + 1].dir;
    const double r = leg.trim_end;
    const glm::dvec3 corner = leg.start + leg.dir * leg.length;
    const glm::dvec3 centre = corner - d1 * r + d2 * r;
    const glm::dvec3 axis = glm::cross(d1, d2);
    for (int k = 1; k <= style.bend_pieces; ++k) {
      const double c = bend_table[k].first, s = bend_table[k].second;
      rings.push_back(
          Ring{centre - d2 * (r * c) + d1 * (r * s), rotateAbout(u, axis, s, c), rotateAbout(v, axis, s, c)});
    }
    u = rings.back().u;
    v = rings.back().v;
  }
  assert(rings.size() == ring_count);
  builder.tube(rings, style.radius, style.segments, color, style.cap_start, style.cap_end);
  assert(flanges.size() == flange_count);
  for (const Ring& f : flanges) flange(builder, f, style, color);
}

}  // namespace tessera::plant
