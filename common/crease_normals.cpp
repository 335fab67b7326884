// Vertex normals with a crease angle: area- and angle-weighted face normals
// (the corner angle weighting of Thuermer and Wuethrich, 1998, times the
// face's area) summed per smoothing group of a vertex, groups split where
// faces meet at more than the crease angle. O(triangles x kNormalSlots).
#include "common/crease_normals.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace tessera {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::uint32_t kNoVertex = std::numeric_limits<std::uint32_t>::max();

bool isZero(const glm::vec3& v) { return v.x == 0.0f && v.y == 0.0f && v.z == 0.0f; }

// The face's unit normal and area, and its corner angles when asked. False
// for a face without area. Edges are scaled by their largest component first, so that
// coordinates near the double range neither overflow nor underflow.
struct FaceShape {
  glm::dvec3 normal{0.0};
  double area = 0.0;
  double angle[3] = {0.0, 0.0, 0.0};
};

double angleBetween(const glm::dvec3& u, const glm::dvec3& v) {
  return std::atan2(glm::length(glm::cross(u, v)), glm::dot(u, v));
}

bool faceShape(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, FaceShape& out, bool with_angles) {
  glm::dvec3 ab = b - a, ac = c - a, bc = c - b;
  double scale = 0.0;
  for (const glm::dvec3* e : {&ab, &ac, &bc}) {
    scale = std::max({scale, std::fabs(e->x), std::fabs(e->y), std::fabs(e->z)});
  }
  if (!(scale > 0.0) || !std::isfinite(scale)) return false;
  ab /= scale, ac /= scale, bc /= scale;
  const glm::dvec3 n = glm::cross(ab, ac);
  const double len = glm::length(n);
  if (!(len > 0.0) || !std::isfinite(len)) return false;
  out.normal = n / len;
  out.area = 0.5 * len * scale * scale;
  if (!with_angles) return true;
  out.angle[0] = angleBetween(ab, ac);
  out.angle[1] = angleBetween(-ab, bc);
  out.angle[2] = kPi - out.angle[0] - out.angle[1];
  return true;
}

// The open group of `slots` nearest `n` (largest cosine), -1 when none is open.
int nearestGroup(const NormalSlots& slots, const glm::dvec3& n, double& cos_out) {
  int best = -1;
  cos_out = -2.0;
  for (int k = 0; k < kNormalSlots; ++k) {
    if (isZero(slots.sum[k])) continue;
    const double c = glm::dot(glm::normalize(glm::dvec3(slots.sum[k])), n);
    if (c > cos_out) cos_out = c, best = k;
  }
  return best;
}

void addToGroups(NormalSlots& slots, const glm::dvec3& n, double weight, double cos_crease) {
  // Weights are relative within a vertex; clamped so that a float sum of
  // huge faces stays finite.
  const float w = static_cast<float>(std::min(weight, 1e30));
  if (!(w > 0.0f)) return;
  const glm::vec3 add = glm::vec3(n) * w;
  double c = 0.0;
  const int best = nearestGroup(slots, n, c);
  if (best >= 0 && c >= cos_crease) {
    slots.sum[best] += add;
    return;
  }
  for (glm::vec3& s : slots.sum) {
    if (isZero(s)) {
      s = add;
      return;
    }
  }
  slots.sum[best] += add;
}

}  // namespace

CreaseNormalRule::CreaseNormalRule(double crease_angle_deg)
    : angle_deg_(std::clamp(crease_angle_deg, 0.0, 180.0)), cos_crease_(std::cos(angle_deg_ * kPi / 180.0)) {}

void CreaseNormalRule::addFace(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, NormalSlots& sa,
                               NormalSlots& sb, NormalSlots& sc) const {
  FaceShape f;
  if (!faceShape(a, b, c, f, true)) return;
  addToGroups(sa, f.normal, f.area * f.angle[0], cos_crease_);
  addToGroups(sb, f.normal, f.area * f.angle[1], cos_crease_);
  addToGroups(sc, f.normal, f.area * f.angle[2], cos_crease_);
}

int CreaseNormalRule::cornerNormal(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                                   const NormalSlots& slots, glm::vec3& out) const {
  FaceShape f;
  int group = -1;
  if (faceShape(a, b, c, f, false)) {
    double cos_best = 0.0;
    group = nearestGroup(slots, f.normal, cos_best);
  } else {
    // No plane of its own: the heaviest group.
    double heaviest = 0.0;
    for (int k = 0; k < kNormalSlots; ++k) {
      const double len = glm::length(glm::dvec3(slots.sum[k]));
      if (len > heaviest) heaviest = len, group = k;
    }
  }
  if (group < 0) {
    out = f.area > 0.0 ? glm::vec3(f.normal) : glm::vec3(0.0f, 0.0f, 1.0f);
    return 0;
  }
  out = glm::vec3(glm::normalize(glm::dvec3(slots.sum[group])));
  return group;
}

void applyCreaseNormals(Mesh& mesh, const CreaseNormalRule& rule) {
  if (mesh.hasNormals()) return;
  const std::size_t vertices = mesh.positions.size();
  std::vector<NormalSlots> slots(vertices);
  const auto& p = mesh.positions;
  auto& idx = mesh.indices;
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
    rule.addFace(p[idx[t]], p[idx[t + 1]], p[idx[t + 2]], slots[idx[t]], slots[idx[t + 1]], slots[idx[t + 2]]);
  }
  // A vertex's first group keeps its index; each further group it needs
  // becomes a new vertex at the end.
  std::vector<std::array<std::uint32_t, kNormalSlots>> split(vertices);
  for (auto& s : split) s.fill(kNoVertex);
  std::vector<bool> used(vertices, false);
  mesh.normals.assign(vertices, glm::vec3(0.0f, 0.0f, 1.0f));
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
    const glm::dvec3 a = p[idx[t]], b = p[idx[t + 1]], c = p[idx[t + 2]];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = idx[t + k];
      glm::vec3 n;
      const int group = rule.cornerNormal(a, b, c, slots[v], n);
      std::uint32_t& target = split[v][group];
      if (target == kNoVertex) {
        if (!used[v]) {
          target = v;
          used[v] = true;
        } else {
          target = static_cast<std::uint32_t>(mesh.positions.size());
          mesh.positions.push_back(p[v]);
          if (mesh.hasColors()) mesh.colors.push_back(mesh.colors[v]);
          mesh.normals.emplace_back();
        }
        mesh.normals[target] = n;
      }
      idx[t + k] = target;
    }
  }
}

}  // namespace tessera
