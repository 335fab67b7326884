// Helpers for the TriangleSource tests: drain a source, list a Mesh's
// triangles the same way, and hash a stream bit for bit.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include "common/mesh.h"
#include "input/triangle_source.h"

namespace tessera::test {

using Corners = std::array<double, 9>;  // one triangle: three corners, x y z each

// Everything a source yields, in order.
struct Drained {
  std::vector<Corners> triangles;
  std::vector<glm::vec3> normals;
  std::vector<Rgba8> colors;
  std::size_t batches = 0;
  std::size_t largest_batch = 0;
};

inline Drained drain(TriangleSource& source, std::size_t batch_size) {
  Drained d;
  TriangleBatch batch;
  while (source.next(batch, batch_size)) {
    ++d.batches;
    d.largest_batch = std::max(d.largest_batch, batch.triangleCount());
    for (std::size_t t = 0; t < batch.triangleCount(); ++t) {
      Corners c;
      for (int k = 0; k < 3; ++k) {
        for (int a = 0; a < 3; ++a) c[3 * k + a] = batch.corners[3 * t + k][a];
      }
      d.triangles.push_back(c);
    }
    d.normals.insert(d.normals.end(), batch.normals.begin(), batch.normals.end());
    d.colors.insert(d.colors.end(), batch.colors.begin(), batch.colors.end());
  }
  return d;
}

inline std::vector<Corners> triangles(const Mesh& mesh) {
  std::vector<Corners> out;
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    Corners c;
    for (int k = 0; k < 3; ++k) {
      const glm::dvec3& p = mesh.positions[mesh.indices[3 * t + k]];
      for (int a = 0; a < 3; ++a) c[3 * k + a] = p[a];
    }
    out.push_back(c);
  }
  return out;
}

inline std::vector<Corners> sorted(std::vector<Corners> v) {
  std::sort(v.begin(), v.end());
  return v;
}

// FNV-1a over the bytes of every corner, normal and colour.
inline std::uint64_t hashOf(const Drained& d) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto add = [&h](const void* p, std::size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  };
  for (const Corners& c : d.triangles) add(c.data(), sizeof c);
  for (const glm::vec3& n : d.normals) add(&n, sizeof n);
  for (const Rgba8& c : d.colors) add(&c, sizeof c);
  return h;
}

}  // namespace tessera::test
