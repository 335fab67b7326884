// Streaming file sources: STL binary and ascii (detection, round trip,
// normals, refusal of truncated files and lying counts with the byte offset)
// and OBJ/PLY streams that hold exactly the triangles of the Mesh readers,
// whatever the batch size; on generated files and on ../shared/data/models.
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/mesh_reader.h"
#include "input/sources.h"
#include "source_testing.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::drain;
using test::errorOf;
using test::put;
using test::sorted;
using test::TempDir;

// A tetrahedron with outward facet normals.
const char kAsciiTetra[] =
    "solid tetra made by hand\n"
    "  facet normal 0 0 -1\n"
    "    outer loop\n"
    "      vertex 0 0 0\n"
    "      vertex 0 1 0\n"
    "      vertex 1 0 0\n"
    "    endloop\n"
    "  endfacet\n"
    "  facet normal 0 -1 0\n"
    "    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n      vertex 0 0 1\n    endloop\n"
    "  endfacet\n"
    "  facet normal -1 0 0\n"
    "    outer loop\n      vertex 0 0 0\n      vertex 0 0 1\n      vertex 0 1 0\n    endloop\n"
    "  endfacet\n"
    "  facet normal 0 0 0\n"  // zero: recomputed from the corners
    "    outer loop\n      vertex 1 0 0\n      vertex 0 1 0\n      vertex 0 0 1\n    endloop\n"
    "  endfacet\n"
    "endsolid tetra made by hand\n";

struct Facet {
  float n[3];
  float v[9];
};

std::string binaryStl(const std::vector<Facet>& facets, const std::string& header_text,
                      std::uint32_t count_override = 0xffffffffu) {
  std::string out = header_text;
  out.resize(80, ' ');
  put<std::uint32_t>(out, count_override == 0xffffffffu ? static_cast<std::uint32_t>(facets.size()) : count_override,
                     false);
  for (const Facet& f : facets) {
    for (float x : f.n) put<float>(out, x, false);
    for (float x : f.v) put<float>(out, x, false);
    put<std::uint16_t>(out, 0, false);
  }
  return out;
}

const std::vector<Facet> kTetra = {
    {{0, 0, -1}, {0, 0, 0, 0, 1, 0, 1, 0, 0}},
    {{0, -1, 0}, {0, 0, 0, 1, 0, 0, 0, 0, 1}},
    {{-1, 0, 0}, {0, 0, 0, 0, 0, 1, 0, 1, 0}},
    {{0, 0, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 1}},
};

TEST(StlSource, AsciiAndBinaryGiveTheSameTriangles) {
  TempDir dir;
  const std::string ascii = dir.write("tetra.stl", kAsciiTetra);
  // A binary file whose header starts with "solid", as some exporters write.
  const std::string binary = dir.write("tetra_bin.STL", binaryStl(kTetra, "solid binary really"));
  auto a = openTriangleSource(ascii);
  auto b = openTriangleSource(binary);
  EXPECT_EQ(a->description(), ascii + " (ascii STL)");
  EXPECT_EQ(b->description(), binary + " (binary STL)");
  ASSERT_TRUE(a->hasNormals());
  EXPECT_FALSE(a->hasColors());
  const test::Drained da = drain(*a, 100);
  const test::Drained db = drain(*b, 3);
  ASSERT_EQ(da.triangles.size(), 4u);
  EXPECT_EQ(da.triangles, db.triangles);
  EXPECT_EQ(test::hashOf(da), test::hashOf(db));
  // The crease rule's normals, not the facets' (one is zero): a
  // tetrahedron's faces meet at 109 degrees, so each corner takes its face's.
  EXPECT_EQ(da.normals[0], glm::vec3(0, 0, -1));
  const float s = 1.0f / std::sqrt(3.0f);
  for (int k = 9; k < 12; ++k) {
    EXPECT_NEAR(da.normals[k].x, s, 1e-6f);
    EXPECT_NEAR(da.normals[k].y, s, 1e-6f);
    EXPECT_NEAR(da.normals[k].z, s, 1e-6f);
  }
  EXPECT_EQ(a->report().triangles, 4u);
  EXPECT_EQ(a->progressDone(), a->progressTotal());

  // The Mesh path welds the corners: a closed tetrahedron of 4 vertices.
  ReadReport report;
  const Mesh mesh = readMesh(binary, &report);
  EXPECT_EQ(mesh.vertexCount(), 4u);
  EXPECT_EQ(mesh.triangleCount(), 4u);
  EXPECT_FALSE(mesh.hasNormals());  // left to applyCreaseNormals, as loadScene does
  EXPECT_EQ(sorted(test::triangles(mesh)), sorted(da.triangles));
  EXPECT_EQ(sorted(test::triangles(readStl(ascii))), sorted(da.triangles));
}

TEST(StlSource, DropsAndCountsBadFacetsLikeTheMeshReader) {
  TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Facet> facets = kTetra;
  facets.push_back({{0, 0, 1}, {0, 0, 0, 0, 0, 0, 1, 1, 1}});    // repeated corner
  facets.push_back({{0, 0, 1}, {nan, 0, 0, 1, 0, 0, 0, 1, 0}});  // NaN corner
  facets.push_back({{0, 0, 2}, {0, 0, 5, 1, 0, 5, 0, 1, 5}});    // normal not unit
  const std::string path = dir.write("bad.stl", binaryStl(facets, "bad facets"));
  auto source = openTriangleSource(path);
  const test::Drained d = drain(*source, 2);
  ReadReport mesh_report;
  const Mesh mesh = readStl(path, &mesh_report);
  EXPECT_EQ(sorted(d.triangles), sorted(test::triangles(mesh)));
  EXPECT_EQ(source->report().triangles, 5u);
  EXPECT_EQ(source->report().degenerate_dropped, 1u);
  EXPECT_EQ(source->report().non_finite_dropped, 1u);
  EXPECT_EQ(source->report().summary(), mesh_report.summary());
  EXPECT_EQ(d.normals.back(), glm::vec3(0, 0, 1));
}

TEST(StlSource, RefusesTruncatedFilesAndLyingCountsWithTheByteOffset) {
  TempDir dir;
  std::string bytes = binaryStl(kTetra, "tetra");  // 84 + 200 bytes
  const std::string cut = dir.write("cut.stl", bytes.substr(0, bytes.size() - 7));
  std::string msg = errorOf([&] { openTriangleSource(cut); });
  EXPECT_NE(msg.find("cut.stl: byte 277: file ends inside facet 3 of 4"), std::string::npos) << msg;
  EXPECT_NE(errorOf([&] { readMesh(cut); }).find("byte 277"), std::string::npos);

  const std::string lies = dir.write("lies.stl", binaryStl(kTetra, "tetra", 3));
  msg = errorOf([&] { openTriangleSource(lies); });
  EXPECT_NE(msg.find("lies.stl: byte 234: 50 bytes after the last of the 3 facets"), std::string::npos) << msg;
  const std::string too_many = dir.write("many.stl", binaryStl(kTetra, "tetra", 1000));
  msg = errorOf([&] { openTriangleSource(too_many); });
  EXPECT_NE(msg.find("byte 284: file ends inside facet 4 of 1000"), std::string::npos) << msg;

  const std::string header = dir.write("header.stl", std::string(40, '\0'));
  msg = errorOf([&] { openTriangleSource(header); });
  EXPECT_NE(msg.find("byte 40: file ends inside the 84-byte binary STL header"), std::string::npos) << msg;

  std::string ascii = kAsciiTetra;
  const std::string ascii_cut = dir.write("acut.stl", ascii.substr(0, ascii.find("endloop")));
  msg = errorOf([&] { drain(*openTriangleSource(ascii_cut), 10); });
  EXPECT_NE(msg.find("acut.stl: line 7: expected 'vertex' or 'endloop', found the end of the file"), std::string::npos)
      << msg;
  const std::string garbage = dir.write("g.stl", "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 zero 0\n");
  msg = errorOf([&] { drain(*openTriangleSource(garbage), 10); });
  EXPECT_NE(msg.find("line 4: expected a number for the y coordinate of a vertex, found 'zero'"), std::string::npos)
      << msg;
}

TEST(FileSources, RefuseUnknownExtensions) {
  const std::string msg = errorOf([] { openTriangleSource("/tmp/model.3ds"); });
  EXPECT_NE(msg.find("valid extensions: .obj, .ply, .stl"), std::string::npos) << msg;
}

// The source's stream and the Mesh reader's triangles are the same set, and
// the stream is the same whatever the batch size.
void expectSameAsMeshReader(const std::string& path) {
  SCOPED_TRACE(path);
  ReadReport mesh_report;
  const Mesh mesh = readMesh(path, &mesh_report);
  std::uint64_t first_hash = 0;
  for (std::size_t batch : {std::size_t{1}, std::size_t{7}, std::size_t{100000}}) {
    auto source = openTriangleSource(path);
    const test::Drained d = drain(*source, batch);
    EXPECT_LE(d.largest_batch, batch);
    if (batch == 1) {
      EXPECT_EQ(sorted(d.triangles), sorted(test::triangles(mesh)));
      EXPECT_EQ(source->report().summary(), mesh_report.summary());
      EXPECT_EQ(source->hasColors(), mesh.hasColors() && path.find(".obj") == std::string::npos);
      if (source->hasNormals()) {
        EXPECT_EQ(d.normals.size(), 3 * d.triangles.size());
      }
      for (const glm::vec3& n : d.normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
      first_hash = test::hashOf(d);
    } else {
      EXPECT_EQ(test::hashOf(d), first_hash) << "batch " << batch;
    }
    EXPECT_EQ(source->progressDone(), source->progressTotal());
  }
}

TEST(FileSources, ObjStreamMatchesReadObj) {
  TempDir dir;
  // Polygons, negative indices, normals, a bad index, a degenerate face, a
  // NaN vertex, a two-corner face, a continued line.
  std::string obj = "# test\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv nan 0 0\nvn 0 0 1\nvn 0 0 2\n";
  obj += "f 1//1 2//1 3//2 4//1\nf -5 -4 -3\nf 1 2 99\nf 1 1 2\nf 1 5 2\nf 1 2\nf 1 3 \\\n 4\n";
  for (int i = 0; i < 40; ++i) {
    obj += "v " + std::to_string(i) + " 2 " + std::to_string(i % 3) + "\n";
    if (i >= 2) obj += "f -1 -2 -3\n";
  }
  expectSameAsMeshReader(dir.write("t.obj", obj));
  // No normals at all.
  expectSameAsMeshReader(dir.write("plain.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nf 1 2 3\nf 2 4 3\n"));
}

std::string plyHeader(const char* format, int vertices, int faces, bool strips) {
  std::string h = std::string("ply\nformat ") + format + " 1.0\nelement vertex " + std::to_string(vertices) +
                  "\nproperty float x\nproperty float y\nproperty float z\nproperty float quality\n"
                  "property float nx\nproperty float ny\nproperty float nz\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  h += std::string("element ") + (strips ? "tristrips " : "face ") + std::to_string(faces) + "\n";
  h += "property uchar flags\nproperty list uchar int vertex_indices\nend_header\n";
  return h;
}

TEST(FileSources, PlyStreamMatchesReadPlyInEveryFormat) {
  TempDir dir;
  constexpr int kGrid = 9;  // kGrid x kGrid vertices
  for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    for (bool strips : {false, true}) {
      const bool big = std::string(format) == "binary_big_endian";
      const bool ascii = std::string(format) == "ascii";
      const int faces = strips ? kGrid - 1 : (kGrid - 1) * (kGrid - 1);
      std::string body = plyHeader(format, kGrid * kGrid + 1, faces + 1, strips);
      auto vertex = [&](float x, float y, float z) {
        const float v[7] = {x, y, z, 0.5f, 0.0f, 0.0f, 1.0f};
        if (ascii) {
          for (float f : v) body += std::to_string(f) + " ";
          body += "200 100 50\n";
        } else {
          for (float f : v) put<float>(body, f, big);
          body += "\xc8\x64\x32";
        }
      };
      auto face = [&](const std::vector<int>& idx) {
        if (ascii) {
          body += "0 ";
          body += std::to_string(idx.size());
          for (int i : idx) {
            body += ' ';
            body += std::to_string(i);
          }
          body += "\n";
        } else {
          body += '\0';
          body += static_cast<char>(idx.size());
          for (int i : idx) put<std::int32_t>(body, i, big);
        }
      };
      for (int j = 0; j < kGrid; ++j) {
        for (int i = 0; i < kGrid; ++i)
          vertex(static_cast<float>(i), static_cast<float>(j), 0.1f * static_cast<float>(i * j));
      }
      vertex(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
      if (strips) {
        for (int j = 0; j + 1 < kGrid; ++j) {
          std::vector<int> s;
          for (int i = 0; i < kGrid; ++i) {
            s.push_back(j * kGrid + i);
            s.push_back((j + 1) * kGrid + i);
          }
          if (j == 2) s.push_back(-1);  // restart at the end
          face(s);
        }
      } else {
        for (int j = 0; j + 1 < kGrid; ++j) {
          for (int i = 0; i + 1 < kGrid; ++i) {
            const int a = j * kGrid + i;
            face({a, a + 1, a + kGrid + 1, a + kGrid});
          }
        }
      }
      face({0, kGrid * kGrid, 1, 999});  // NaN vertex, index out of range
      expectSameAsMeshReader(dir.write(std::string(format) + (strips ? "_s" : "_f") + ".ply", body));
      auto source = openTriangleSource(dir.path(std::string(format) + (strips ? "_s" : "_f") + ".ply"));
      EXPECT_TRUE(source->hasColors());
      EXPECT_TRUE(source->hasNormals());
      const test::Drained d = drain(*source, 5);
      EXPECT_EQ(d.colors.at(0).r, 200);
      EXPECT_EQ(d.colors.at(0).b, 50);
      EXPECT_EQ(d.normals.at(0), glm::vec3(0, 0, 1));
    }
  }
}

TEST(FileSources, PlyFacesBeforeVerticesAreRefusedForStreaming) {
  TempDir dir;
  const std::string path =
      dir.write("late.ply",
                "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
                "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
                "3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n");
  EXPECT_EQ(readPly(path).triangleCount(), 1u);
  const std::string msg = errorOf([&] { drain(*openTriangleSource(path), 10); });
  EXPECT_NE(msg.find("late.ply: line 3: element 'face' comes before the vertices"), std::string::npos) << msg;
}

TEST(FileSources, RealModelsMatchTheMeshReaders) {
  const std::filesystem::path dir = TESSERA_MODELS_DIR;
  if (!std::filesystem::is_directory(dir)) {
    GTEST_SKIP() << "no models at " << dir << " (../shared/data/models): real-file checks skipped";
  }
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::string ext = entry.path().extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".obj" && ext != ".ply" && ext != ".stl") continue;
    if (entry.file_size() > (std::uintmax_t{64} << 20)) continue;  // keep the test fast
    expectSameAsMeshReader(entry.path().string());
    ++checked;
  }
  if (checked == 0) GTEST_SKIP() << "no .obj/.ply/.stl files in " << dir;
}

}  // namespace
}  // namespace tessera
