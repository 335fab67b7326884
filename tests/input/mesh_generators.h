// Generated OBJ and binary PLY grids for the vertex store tests and the
// throughput figures: a wavy height field of `side` x `side` vertices, two
// triangles per quad, faces in row order (the locality exporters give) or
// shuffled (the worst case for a block cache).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "test_files.h"

namespace tessera::test {

struct GridMesh {
  int side = 0;
  bool shuffled = false;
  // Quads as the index of their lower-left vertex, in file order.
  std::vector<std::uint32_t> quads() const {
    std::vector<std::uint32_t> q;
    q.reserve(static_cast<std::size_t>(side - 1) * (side - 1));
    for (int j = 0; j + 1 < side; ++j) {
      for (int i = 0; i + 1 < side; ++i) q.push_back(static_cast<std::uint32_t>(j * side + i));
    }
    if (shuffled) std::shuffle(q.begin(), q.end(), std::mt19937_64(7));
    return q;
  }
  double height(int i, int j) const { return 0.25 * std::sin(0.37 * i) * std::cos(0.23 * j) + 1e-3 * (i % 7); }
};

// Writes with stdio in large chunks: a few million vertices in seconds.
class ChunkWriter {
 public:
  explicit ChunkWriter(const std::string& path) : file_(std::fopen(path.c_str(), "wb")) {
    if (file_ == nullptr) throw std::runtime_error("cannot write " + path);
  }
  ~ChunkWriter() {
    flush();
    std::fclose(file_);
  }
  std::string& buffer() {
    if (buffer_.size() > (std::size_t{4} << 20)) flush();
    return buffer_;
  }

 private:
  void flush() {
    std::fwrite(buffer_.data(), 1, buffer_.size(), file_);
    buffer_.clear();
  }
  std::FILE* file_;
  std::string buffer_;
};

// OBJ with a normal per vertex ("f a//a b//b c//c"), a quad face and a face
// with an out-of-range index every `bad_every` quads (0: none), and negative
// indices on every other row.
inline void writeGridObj(const std::string& path, const GridMesh& g, int bad_every = 0) {
  ChunkWriter w(path);
  char line[160];
  for (int j = 0; j < g.side; ++j) {
    for (int i = 0; i < g.side; ++i) {
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\nvn %.9g %.9g 1\n", 0.5 * i, 0.5 * j, g.height(i, j),
                    0.01 * (i % 5), -0.02 * (j % 3));
      w.buffer() += line;
    }
  }
  const long long n = static_cast<long long>(g.side) * g.side;
  std::size_t count = 0;
  for (std::uint32_t q : g.quads()) {
    const long long a = q + 1, b = a + 1, c = a + g.side + 1, d = a + g.side;
    if (count % 3 == 0) {
      std::snprintf(line, sizeof line, "f %lld//%lld %lld//%lld %lld//%lld %lld//%lld\n", a, a, b, b, c, c, d, d);
    } else if ((q / g.side) % 2 == 1) {
      std::snprintf(line, sizeof line, "f %lld %lld %lld\nf %lld %lld %lld\n", a - n - 1, b - n - 1, c - n - 1,
                    a - n - 1, c - n - 1, d - n - 1);
    } else {
      std::snprintf(line, sizeof line, "f %lld//%lld %lld//%lld %lld//%lld\nf %lld %lld %lld\n", a, a, b, b, c, c, a, c,
                    d);
    }
    w.buffer() += line;
    if (bad_every > 0 && count % static_cast<std::size_t>(bad_every) == 0) {
      std::snprintf(line, sizeof line, "f %lld %lld %lld\n", a, b, n + 5);
      w.buffer() += line;
    }
    ++count;
  }
}

// Binary little-endian PLY with float positions, normals and uchar colours,
// two triangles per quad; returns the byte offset where the faces start.
inline std::uint64_t writeGridPly(const std::string& path, const GridMesh& g) {
  ChunkWriter w(path);
  const std::size_t n = static_cast<std::size_t>(g.side) * g.side;
  const std::vector<std::uint32_t> quads = g.quads();
  std::string& h = w.buffer();
  h += "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) +
       "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
       "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face " +
       std::to_string(2 * quads.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  const std::uint64_t header = h.size();
  for (int j = 0; j < g.side; ++j) {
    for (int i = 0; i < g.side; ++i) {
      std::string& b = w.buffer();
      for (float f : {0.5f * static_cast<float>(i), 0.5f * static_cast<float>(j), static_cast<float>(g.height(i, j)),
                      0.01f * static_cast<float>(i % 5), 0.0f, 1.0f}) {
        put<float>(b, f, false);
      }
      b += static_cast<char>(i % 256);
      b += static_cast<char>(j % 256);
      b += static_cast<char>((i + j) % 256);
    }
  }
  for (std::uint32_t q : quads) {
    std::string& b = w.buffer();
    const auto s = static_cast<std::uint32_t>(g.side);
    const std::uint32_t tris[2][3] = {{q, q + 1, q + s + 1}, {q, q + s + 1, q + s}};
    for (const auto& t : tris) {
      b += '\3';
      for (std::uint32_t v : t) put<std::int32_t>(b, static_cast<std::int32_t>(v), false);
    }
  }
  return header + n * 27;
}

}  // namespace tessera::test
