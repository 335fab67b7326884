// PLY reader: ascii and both binary byte orders, with extra elements,
// properties and lists that must be skipped, polygons, strips, colour types;
// refusals of bad headers and truncated data with the line or byte offset.
#include <cstdint>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/mesh_reader.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::errorOf;
using test::put;
using test::TempDir;

TEST(PlyReader, AsciiWithExtrasQuadsAndPentagons) {
  TempDir dir;
  const std::string path = dir.write("a.ply",
                                     "ply\n"
                                     "format ascii 1.0\n"
                                     "comment made by hand\n"
                                     "obj_info nothing\n"
                                     "element vertex 5\n"
                                     "property float x\n"
                                     "property float confidence\n"
                                     "property float y\n"
                                     "property list uchar int neighbours\n"
                                     "property float z\n"
                                     "element face 3\n"
                                     "property uchar flags\n"
                                     "property list uchar int vertex_indices\n"
                                     "property list uchar float texcoord\n"
                                     "element extra 2\n"
                                     "property int a\n"
                                     "end_header\n"
                                     "0 0.5 0 2 1 2 0\n"
                                     "1 0.5 0 0 0\n"
                                     "1 0.5 1 1 3 0\n"
                                     "0 0.5 1 0 0\n"
                                     "0.5 0.5 1.5 0 0\n"
                                     "7 3 0 1 2 6 0 0 1 0 1 1\n"
                                     "7 4 0 1 2 3 0\n"
                                     "7 5 0 1 2 4 3 2 0.5 0.5\n"
                                     "1\n2\n");
  ReadReport report;
  const Mesh mesh = readPly(path, &report);
  EXPECT_EQ(mesh.vertexCount(), 5u);
  EXPECT_EQ(mesh.positions[4], glm::dvec3(0.5, 1.5, 0));
  EXPECT_EQ(mesh.positions[2], glm::dvec3(1, 1, 0));
  const std::vector<std::uint32_t> expected = {0, 1, 2, 0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 4, 0, 4, 3};
  EXPECT_EQ(mesh.indices, expected);
  EXPECT_EQ(report.polygons_split, 2u);
  EXPECT_EQ(report.triangles, 6u);
  EXPECT_FALSE(mesh.hasNormals());
  EXPECT_FALSE(mesh.hasColors());
}

// The same small mesh in either byte order, with properties of many types
// and lists to skip around the used ones.
std::string binaryPly(bool big_endian, int truncate_to = -1) {
  std::string out = std::string("ply\n") + "format " + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\n"
                    "comment extra elements before and after\n"
                    "element material 1\n"
                    "property list uint16 float32 params\n"
                    "property uchar id\n"
                    "element vertex 4\n"
                    "property double x\n"
                    "property int16 y\n"
                    "property float z\n"
                    "property float nx\n"
                    "property float ny\n"
                    "property float nz\n"
                    "property list int8 uint32 ring\n"
                    "property uchar red\n"
                    "property uchar green\n"
                    "property uchar blue\n"
                    "property uchar alpha\n"
                    "property float64 quality\n"
                    "element face 2\n"
                    "property list uint8 int32 vertex_indices\n"
                    "property list int short skipped\n"
                    "element edge 1\n"
                    "property int vertex1\n"
                    "property int vertex2\n"
                    "end_header\n";
  // material: 3 params + id
  put<std::uint16_t>(out, 3, big_endian);
  for (float f : {1.0f, 2.0f, 3.0f}) put(out, f, big_endian);
  put<std::uint8_t>(out, 9, big_endian);
  const double xs[4] = {0.0, 1.0, 1.0, 0.0};
  const std::int16_t ys[4] = {0, 0, 1, 1};
  for (int i = 0; i < 4; ++i) {
    put(out, xs[i], big_endian);
    put(out, ys[i], big_endian);
    put(out, 0.25f * i, big_endian);
    put(out, 0.0f, big_endian);
    put(out, 0.0f, big_endian);
    put(out, 2.0f, big_endian);  // renormalised to 1
    put<std::int8_t>(out, 2, big_endian);
    put<std::uint32_t>(out, 7, big_endian);
    put<std::uint32_t>(out, 8, big_endian);
    put<std::uint8_t>(out, static_cast<std::uint8_t>(10 * i), big_endian);
    put<std::uint8_t>(out, 200, big_endian);
    put<std::uint8_t>(out, 255, big_endian);
    put<std::uint8_t>(out, 128, big_endian);
    put(out, 0.5, big_endian);
  }
  // A quad, then a triangle; each with a short list to skip.
  put<std::uint8_t>(out, 4, big_endian);
  for (std::int32_t v : {0, 1, 2, 3}) put(out, v, big_endian);
  put<std::int32_t>(out, 1, big_endian);
  put<std::int16_t>(out, -5, big_endian);
  put<std::uint8_t>(out, 3, big_endian);
  for (std::int32_t v : {3, 2, 1}) put(out, v, big_endian);
  put<std::int32_t>(out, 0, big_endian);
  put<std::int32_t>(out, 0, big_endian);
  put<std::int32_t>(out, 1, big_endian);
  if (truncate_to >= 0) out.resize(truncate_to);
  return out;
}

void expectBinaryMesh(const Mesh& mesh) {
  ASSERT_EQ(mesh.vertexCount(), 4u);
  EXPECT_EQ(mesh.positions[2], glm::dvec3(1.0, 1.0, 0.5));
  EXPECT_EQ(mesh.positions[3], glm::dvec3(0.0, 1.0, 0.75));
  const std::vector<std::uint32_t> expected = {0, 1, 2, 0, 2, 3, 3, 2, 1};
  EXPECT_EQ(mesh.indices, expected);
  ASSERT_TRUE(mesh.hasNormals());
  EXPECT_EQ(mesh.normals[1], glm::vec3(0, 0, 1));
  ASSERT_TRUE(mesh.hasColors());
  EXPECT_EQ(mesh.colors[3].r, 30);
  EXPECT_EQ(mesh.colors[3].g, 200);
  EXPECT_EQ(mesh.colors[3].b, 255);
  EXPECT_EQ(mesh.colors[3].a, 128);
}

TEST(PlyReader, BinaryLittleEndianSkipsWhatItDoesNotUse) {
  TempDir dir;
  ReadReport report;
  const Mesh mesh = readPly(dir.write("le.ply", binaryPly(false)), &report);
  expectBinaryMesh(mesh);
  EXPECT_EQ(report.polygons_split, 1u);
}

TEST(PlyReader, BinaryBigEndianGivesTheSameMesh) {
  TempDir dir;
  const Mesh le = readPly(dir.write("le.ply", binaryPly(false)));
  const Mesh be = readPly(dir.write("be.ply", binaryPly(true)));
  expectBinaryMesh(be);
  EXPECT_EQ(le.positions, be.positions);
  EXPECT_EQ(le.indices, be.indices);
  EXPECT_EQ(le.normals, be.normals);
}

TEST(PlyReader, TruncatedBinaryNamesOffsetAndRecord) {
  TempDir dir;
  const std::string full = binaryPly(false);
  const std::size_t header = full.find("end_header\n") + 11;
  const std::size_t material = 2 + 12 + 1;
  const std::size_t vertex = 8 + 2 + 4 * 4 + 1 + 8 + 4 + 8;
  // Cut in the middle of vertex 2.
  const int cut = static_cast<int>(header + material + 2 * vertex + 5);
  const std::string path = dir.write("cut.ply", binaryPly(false, cut));
  std::string msg = errorOf([&] { readPly(path); });
  EXPECT_NE(msg.find(path + ": byte " + std::to_string(cut)), std::string::npos) << msg;
  EXPECT_NE(msg.find("file ends inside vertex 2 of 4"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;

  // Cut inside the second face.
  const int cut2 = static_cast<int>(full.size() - 8 - 12);
  const std::string path2 = dir.write("cut2.ply", binaryPly(true, cut2));
  msg = errorOf([&] { readPly(path2); });
  EXPECT_NE(msg.find("file ends inside face 1 of 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("byte " + std::to_string(cut2)), std::string::npos) << msg;

  // Cut inside the skipped trailing element.
  const int cut3 = static_cast<int>(full.size() - 3);
  msg = errorOf([&] { readPly(dir.write("cut3.ply", binaryPly(false, cut3))); });
  EXPECT_NE(msg.find("file ends inside edge 0 of 1"), std::string::npos) << msg;
}

TEST(PlyReader, ListLengthBeyondTheFileIsTruncation) {
  TempDir dir;
  std::string data =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) put(data, static_cast<float>(i), false);
  put<std::uint32_t>(data, 4000000000u, false);
  const std::string msg = errorOf([&] { readPly(dir.write("lie.ply", data)); });
  EXPECT_NE(msg.find("file ends inside face 0 of 1"), std::string::npos) << msg;
}

TEST(PlyReader, FloatColoursAndDiffuseNames) {
  TempDir dir;
  const std::string path = dir.write("fc.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\n"
                                     "property float x\nproperty float y\nproperty float z\n"
                                     "property float diffuse_red\nproperty float diffuse_green\n"
                                     "property float diffuse_blue\n"
                                     "element face 1\nproperty list uchar uint vertex_index\n"
                                     "end_header\n"
                                     "0 0 0 1 0 0.5\n1 0 0 0 1 2\n0 1 0 -1 0.25 0\n3 0 1 2\n");
  const Mesh mesh = readPly(path);
  ASSERT_TRUE(mesh.hasColors());
  EXPECT_EQ(mesh.colors[0].r, 255);
  EXPECT_EQ(mesh.colors[0].b, 128);
  EXPECT_EQ(mesh.colors[1].b, 255);  // clamped
  EXPECT_EQ(mesh.colors[2].r, 0);    // clamped
  EXPECT_EQ(mesh.colors[2].g, 64);
}

TEST(PlyReader, TriangleStripsWithRestart) {
  TempDir dir;
  std::string data =
      "ply\nformat binary_little_endian 1.0\nelement vertex 7\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n";
  const float pts[7][3] = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {5, 0, 0}, {5, 1, 0}, {6, 0, 0}};
  for (const auto& p : pts) {
    for (float f : p) put(data, f, false);
  }
  const std::int32_t strip[] = {0, 1, 2, 3, -1, 4, 5, 6};
  put<std::int32_t>(data, 8, false);
  for (std::int32_t v : strip) put(data, v, false);
  const Mesh mesh = readPly(dir.write("strip.ply", data));
  const std::vector<std::uint32_t> expected = {0, 1, 2, 2, 1, 3, 4, 5, 6};
  EXPECT_EQ(mesh.indices, expected);
  // Alternating winding keeps every triangle facing the same way.
  for (std::size_t t = 0; t < 3; ++t) {
    const glm::dvec3 a = mesh.positions[mesh.indices[3 * t]];
    const glm::dvec3 b = mesh.positions[mesh.indices[3 * t + 1]];
    const glm::dvec3 c = mesh.positions[mesh.indices[3 * t + 2]];
    EXPECT_LT(glm::cross(b - a, c - a).z, 0.0) << "triangle " << t;
  }
}

TEST(PlyReader, CountsBadIndicesAndDegenerateFaces) {
  TempDir dir;
  const std::string path = dir.write("bad.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\n"
                                     "property float x\nproperty float y\nproperty float z\n"
                                     "element face 5\nproperty list uchar int vertex_indices\n"
                                     "end_header\n"
                                     "0 0 0\n1 0 0\nnan 1 0\n"
                                     "3 0 1 2\n3 0 1 3\n3 0 -1 1\n3 0 0 1\n2 0 1\n");
  ReadReport report;
  const std::string msg = errorOf([&] { readPly(path, &report); });
  EXPECT_NE(msg.find("no usable triangles"), std::string::npos) << msg;
  EXPECT_EQ(report.non_finite_dropped, 1u);
  EXPECT_EQ(report.bad_index_dropped, 2u);
  EXPECT_EQ(report.degenerate_dropped, 2u);
}

TEST(PlyReader, HeaderErrorsNameTheLine) {
  TempDir dir;
  struct Case {
    const char* text;
    const char* line;
    const char* what;
  };
  const Case cases[] = {
      {"plx\nformat ascii 1.0\n", "line 1", "expected 'ply'"},
      {"ply\nformat binary_middle_endian 1.0\n", "line 2", "expected ascii, binary_little_endian or binary_big_endian"},
      {"ply\nformat ascii 2.0\n", "line 2", "expected 1.0"},
      {"ply\nformat ascii 1.0\nelement vertex many\n", "line 3", "'many'"},
      {"ply\nformat ascii 1.0\nproperty float x\n", "line 3", "before any 'element'"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n", "line 4", "expected one of char, uchar"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\n", "line 4", "not an integer type"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nbanana\n", "line 4", "unknown header keyword 'banana'"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "line 4", "no end_header"},
      {"ply\nelement vertex 1\nend_header\n", "line 3", "before any format"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n", "line 3",
       "has no property z"},
      {"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 0\nproperty list uchar int corners\nend_header\n",
       "line 7", "no list property vertex_indices or vertex_index"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const std::string path = dir.write("h" + std::to_string(n++) + ".ply", c.text);
    const std::string msg = errorOf([&] { readPly(path); });
    EXPECT_NE(msg.find(path + ": " + c.line + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.what), std::string::npos) << msg;
  }
  const std::string empty = dir.write("empty.ply", "");
  EXPECT_NE(errorOf([&] { readPly(empty); }).find("empty"), std::string::npos);
}

TEST(PlyReader, AsciiDataErrorsNameLineAndRecord) {
  TempDir dir;
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string msg = errorOf([&] { readPly(dir.write("n.ply", head + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n")); });
  EXPECT_NE(msg.find("line 11"), std::string::npos) << msg;
  EXPECT_NE(msg.find("property 'y' of vertex 1 of 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'x'"), std::string::npos) << msg;

  msg = errorOf([&] { readPly(dir.write("t.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n")); });
  EXPECT_NE(msg.find("file ends inside face 0 of 1"), std::string::npos) << msg;

  msg = errorOf([&] { readPly(dir.write("r.ply", head + "0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n")); });
  EXPECT_NE(msg.find("out of range for uchar"), std::string::npos) << msg;
}

TEST(PlyReader, NoFacesIsRefused) {
  TempDir dir;
  const std::string path = dir.write("cloud.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n");
  const std::string msg = errorOf([&] { readPly(path); });
  EXPECT_NE(msg.find("no faces"), std::string::npos) << msg;
}

}  // namespace
}  // namespace tessera
