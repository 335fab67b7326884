// A coarse level's normals from its own triangles (level_normals.h): the
// crease rule of common/crease_normals.h over the level's faces, welded by
// position, border vertices kept. O(triangles), two hash maps.
#include "builder/level_normals.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "builder/lod_simplifier.h"

namespace tessera::builder {

namespace {

struct PositionHash {
  std::size_t operator()(const glm::dvec3& p) const {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int a = 0; a < 3; ++a) {
      const double v = p[a] == 0.0 ? 0.0 : p[a];
      h = (h ^ std::bit_cast<std::uint64_t>(v)) * 0xff51afd7ed558ccdull;
      h ^= h >> 32;
    }
    return static_cast<std::size_t>(h);
  }
};

}  // namespace

void refreshLevelNormals(Mesh& level, const CreaseNormalRule& rule) {
  assert(level.hasNormals());
  const std::size_t corners = level.indices.size();
  // Vertices split along creases share a position: one id per position.
  std::unordered_map<glm::dvec3, std::uint32_t, PositionHash> ids;
  std::vector<std::uint32_t> id_of(level.positions.size());
  for (std::size_t v = 0; v < level.positions.size(); ++v) {
    id_of[v] = ids.try_emplace(level.positions[v], static_cast<std::uint32_t>(ids.size())).first->second;
  }
  std::unordered_map<std::uint64_t, std::uint32_t> edge_uses;
  edge_uses.reserve(corners);
  for (std::size_t t = 0; t + 2 < corners; t += 3) {
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = id_of[level.indices[t + k]], b = id_of[level.indices[t + (k + 1) % 3]];
      if (a > b) std::swap(a, b);
      ++edge_uses[(std::uint64_t{a} << 32) | b];
    }
  }
  std::vector<bool> border(ids.size(), false);
  for (const auto& [edge, uses] : edge_uses) {
    if (uses == 1) border[edge >> 32] = border[edge & 0xffffffffu] = true;
  }
  std::vector<NormalSlots> slots(ids.size());
  const auto& p = level.positions;
  const auto& idx = level.indices;
  for (std::size_t t = 0; t + 2 < corners; t += 3) {
    rule.addFace(p[idx[t]], p[idx[t + 1]], p[idx[t + 2]], slots[id_of[idx[t]]], slots[id_of[idx[t + 1]]],
                 slots[id_of[idx[t + 2]]]);
  }
  Mesh soup;
  soup.positions.resize(corners);
  soup.normals.resize(corners);
  if (level.hasColors()) soup.colors.resize(corners);
  soup.indices.resize(corners);
  for (std::size_t t = 0; t + 2 < corners; t += 3) {
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t v = idx[t + k];
      soup.positions[t + k] = p[v];
      if (level.hasColors()) soup.colors[t + k] = level.colors[v];
      soup.indices[t + k] = static_cast<std::uint32_t>(t + k);
      if (border[id_of[v]]) {
        soup.normals[t + k] = level.normals[v];
      } else {
        rule.cornerNormal(p[idx[t]], p[idx[t + 1]], p[idx[t + 2]], slots[id_of[v]], soup.normals[t + k]);
      }
    }
  }
  weldVertices(soup);
  level = std::move(soup);
}

}  // namespace tessera::builder
