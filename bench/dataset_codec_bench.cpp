// Prints the payload codec's size and speed: bytes per vertex and per
// triangle, encode and decode MB/s, for the plant (default 1M triangles) cut
// into ~64k-vertex pieces, and optionally for mesh files given on the command
// line. A benchmark that prints figures, never a timed test.
//   tessera-bench-dataset-codec [--triangles N] [mesh.obj|mesh.ply ...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <glm/common.hpp>

#include "common/crease_normals.h"
#include "dataset/payload_codec.h"
#include "input/mesh_reader.h"
#include "input/plant_generator.h"

using namespace tessera;
using namespace tessera::dataset;

namespace {

struct Piece {
  Mesh mesh;
  Box3 box;
};

std::uint64_t spread(std::uint64_t v) {  // 21 bits -> every third bit
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// Triangles in Morton order of their centroids, cut greedily into pieces of at
// most max_vertices distinct vertices: a stand-in for octree leaves.
std::vector<Piece> cutIntoPieces(const Mesh& m, std::size_t max_vertices) {
  const Box3 b = bounds(m);
  const glm::dvec3 e = glm::max(b.size(), glm::dvec3(1e-30));
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(m.triangleCount());
  for (std::uint32_t t = 0; t < order.size(); ++t) {
    const glm::dvec3 c =
        (m.positions[m.indices[3 * t]] + m.positions[m.indices[3 * t + 1]] + m.positions[m.indices[3 * t + 2]]) / 3.0;
    const glm::dvec3 u = (c - b.min) / e * 2097151.0;
    order[t] = {spread(static_cast<std::uint64_t>(u.x)) | spread(static_cast<std::uint64_t>(u.y)) << 1 |
                    spread(static_cast<std::uint64_t>(u.z)) << 2,
                t};
  }
  std::sort(order.begin(), order.end());
  std::vector<Piece> pieces;
  std::vector<std::uint32_t> remap(m.vertexCount(), ~0u);
  std::vector<std::uint32_t> used;
  Piece cur;
  const auto flush = [&] {
    for (std::uint32_t v : used) remap[v] = ~0u;
    used.clear();
    if (!cur.mesh.indices.empty()) cur.box = bounds(cur.mesh), pieces.push_back(std::move(cur));
    cur = Piece{};
  };
  for (const auto& [key, t] : order) {
    if (cur.mesh.positions.size() + 3 > max_vertices) flush();
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = m.indices[3 * t + k];
      if (remap[v] == ~0u) {
        remap[v] = static_cast<std::uint32_t>(cur.mesh.positions.size());
        used.push_back(v);
        cur.mesh.positions.push_back(m.positions[v]);
        if (m.hasNormals()) cur.mesh.normals.push_back(m.normals[v]);
        if (m.hasColors()) cur.mesh.colors.push_back(m.colors[v]);
      }
      cur.mesh.indices.push_back(remap[v]);
    }
  }
  flush();
  return pieces;
}

double seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

void run(const char* label, const std::vector<Piece>& pieces, bool colors, int normal_bits, bool zstd) {
  PayloadOptions po;
  po.keep_normals = true;
  po.keep_colors = colors;
  po.normal_bits = normal_bits;
  po.compress = zstd;
  std::vector<EncodedPayload> enc(pieces.size());
  std::string error;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (!encodePayload(MeshView::of(pieces[i].mesh), pieces[i].box, po, enc[i], error)) {
      std::fprintf(stderr, "encode: %s\n", error.c_str());
      return;
    }
  }
  const double t_enc = seconds(t0);
  std::uint64_t vertices = 0, triangles = 0, bytes = 0;
  const auto t1 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    PayloadExpectation ex{pieces[i].box, pieces[i].box.center(), enc[i].vertex_count, enc[i].triangle_count, true,
                          colors};
    NodeGeometry g;
    if (!decodePayload(enc[i].bytes.data(), enc[i].bytes.size(), ex, g, error)) {
      std::fprintf(stderr, "decode: %s\n", error.c_str());
      return;
    }
    vertices += g.vertexCount(), triangles += g.triangleCount(), bytes += enc[i].bytes.size();
  }
  const double t_dec = seconds(t1);
  // MB/s of the decoded, GPU-ready form: 20-byte vertices and 4-byte indices.
  const double gpu_mb = (vertices * 20.0 + triangles * 12.0) / 1e6;
  std::printf(
      "%-8s colors=%d normals=oct%-2d zstd=%d  %7.2f B/vertex %6.2f B/triangle  encode %7.1f MB/s  decode %7.1f MB/s  "
      "(%zu pieces, %llu vertices, %llu triangles, %.2f MB)\n",
      label, colors, normal_bits, zstd, double(bytes) / vertices, double(bytes) / triangles, gpu_mb / t_enc,
      gpu_mb / t_dec, pieces.size(), static_cast<unsigned long long>(vertices),
      static_cast<unsigned long long>(triangles), bytes / 1e6);
}

void report(const char* label, const Mesh& m, bool has_colors) {
  const std::vector<Piece> pieces = cutIntoPieces(m, 65536);
  for (int bits : {8, 16}) {
    for (bool zstd : {false, true}) {
      run(label, pieces, false, bits, zstd);
      if (has_colors) run(label, pieces, true, bits, zstd);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t triangles = 1'000'000;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--triangles") == 0 && i + 1 < argc) {
      triangles = std::stoull(argv[++i]);
    } else if (argv[i][0] == '-') {
      const bool help = std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0;
      std::fprintf(help ? stdout : stderr,
                   "%stessera-bench-dataset-codec: bytes and MB/s of the payload codec on the plant (cut into "
                   "~64k-vertex pieces) and on mesh files.\nUsage: tessera-bench-dataset-codec [--triangles N] "
                   "[MESH.obj|.ply|.stl ...]   (N: the plant's triangles, default 1000000)\n",
                   help ? "" : ("unknown option " + std::string(argv[i]) + "\n").c_str());
      return help ? 0 : 1;
    } else {
      files.emplace_back(argv[i]);
    }
  }
  std::printf("payload codec: B/vertex and B/triangle on disk; MB/s of the decoded 20 B/vertex + 12 B/triangle form\n");
  PlantOptions po;
  po.target_triangles = triangles;
  report("plant", generatePlant(po), true);
  for (const std::string& f : files) {
    try {
      Mesh m = readMesh(f);
      applyCreaseNormals(m);
      report(f.substr(f.find_last_of('/') + 1).c_str(), m, m.hasColors());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
  }
  return 0;
}
