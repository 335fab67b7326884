// Building blocks of the procedural plant: a platform-independent PRNG and
// sine/cosine, and geometric primitives (boxes, surfaces of revolution, swept
// pipes with bends) whose vertex and triangle counts are known exactly before
// they are emitted. Private to input/.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::plant {

// xoshiro256** (Blackman and Vigna, "Scrambled linear pseudorandom number
// generators", 2018), seeded through splitmix64. Integer arithmetic only, so
// every platform draws the same numbers.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  std::uint64_t next();
  double uniform();  // [0, 1), 53 bits
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int below(int n);  // [0, n), n > 0
  bool chance(double p) { return uniform() < p; }

 private:
  std::uint64_t s_[4];
};

// Hash of a seed and a salt, for independent sub-streams (splitmix64 mixing).
std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t salt);

// sin and cos of an angle given in turns (1 turn = 2 pi), from a polynomial on
// [-pi/4, pi/4] with only + - * /: bit-identical on every IEEE-754 platform
// (libm's sin and cos are not). Exact at multiples of a quarter turn.
void sinCosTurns(double turns, double& s, double& c);

// One ring of a swept tube: its centre and two unit vectors spanning the
// ring's plane; u x v is the direction of travel.
struct Ring {
  glm::dvec3 center;
  glm::dvec3 u, v;
};

// A point of a surface of revolution's profile: `radius` from the axis,
// `height` along it, and the outward normal's radial and axial parts. A point
// with join = false starts a new strip (a hard edge or a gap). The surface is
// outward facing when the profile goes up on the outside and inward across
// the top (bottom centre -> rim -> top -> top centre for a closed solid).
struct ProfilePoint {
  double radius, height;
  double normal_radial, normal_axial;
  bool join = true;
};

// Appends primitives to a Mesh, or, when built with no mesh, only counts what
// they would add. Both modes advance the same counters, so a counting pass
// predicts the emitting pass exactly. Colours are per primitive.
class MeshBuilder {
 public:
  explicit MeshBuilder(Mesh* out) : out_(out) {}

  bool counting() const { return out_ == nullptr; }
  std::uint64_t vertices() const { return vertices_; }
  std::uint64_t triangles() const { return triangles_; }

  // Parallelepiped at `corner` spanned by e0, e1, e2 with (e0 x e1) . e2 > 0;
  // a face of its own (4 vertices, flat normal) per side: 24 vertices, 12
  // triangles.
  void box(const glm::dvec3& corner, const glm::dvec3& e0, const glm::dvec3& e1, const glm::dvec3& e2, Rgba8 color);
  void axisBox(const glm::dvec3& lo, const glm::dvec3& hi, Rgba8 color) {
    box(lo, {hi.x - lo.x, 0.0, 0.0}, {0.0, hi.y - lo.y, 0.0}, {0.0, 0.0, hi.z - lo.z}, color);
  }
  // A box of cross-section w x h whose centre line runs from a to b (any
  // direction); `up_hint` must not be parallel to b - a.
  void beam(const glm::dvec3& a, const glm::dvec3& b, double w, double h, Rgba8 color,
            const glm::dvec3& up_hint = {0.0, 0.0, 1.0});

  // Horizontal grid of nx x ny upward-facing quads at height z over
  // [x0, x1] x [y0, y1] with shared vertices: (nx+1)(ny+1) vertices, 2 nx ny
  // triangles.
  void groundGrid(double x0, double y0, double x1, double y1, double z, int nx, int ny, Rgba8 color);

  // Surface of revolution of `profile` (n points) around the axis through
  // `origin` along w = u x v, with `segments` around. Triangles: per joined
  // pair, 2 x segments, or segments when one end has radius 0.
  void lathe(const glm::dvec3& origin, const glm::dvec3& u, const glm::dvec3& v, const glm::dvec3& w,
             const ProfilePoint* profile, int n, int segments, Rgba8 color);

  // Tube of `radius` through `rings` (smooth normals, segments vertices per
  // ring), optionally closed with flat caps: 2 x segments triangles per
  // consecutive ring pair, segments per cap.
  void tube(const std::vector<Ring>& rings, double radius, int segments, Rgba8 color, bool cap_start, bool cap_end);
  void countTube(std::size_t rings, int segments, bool cap_start, bool cap_end);

 private:
  void reserveCheck(std::uint64_t add_vertices);
  void vertex(const glm::dvec3& p, const glm::dvec3& n, Rgba8 color);
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c);

  Mesh* out_;
  std::uint64_t vertices_ = 0;
  std::uint64_t triangles_ = 0;
};

// A pipe along a polyline whose consecutive legs are perpendicular (90 degree
// bends, rounded with `bend_radius`, reduced where a leg is too short) or
// straight on. Straight legs are cut into pieces of at most `max_piece_m`;
// each bend into `bend_pieces`. With `flanges`, a flange ring marks each leg's
// ends and the pipe's ends.
struct PipeStyle {
  double radius = 0.1;
  double bend_radius = 0.3;
  int segments = 12;
  int bend_pieces = 4;
  double max_piece_m = 6.0;
  bool cap_start = true, cap_end = true;
  bool flanges = false;
};
void pipe(MeshBuilder& builder, const std::vector<glm::dvec3>& points, const PipeStyle& style, Rgba8 color);

// Unit length of v, in double (IEEE sqrt, so deterministic).
glm::dvec3 unit(const glm::dvec3& v);

}  // namespace tessera::plant
