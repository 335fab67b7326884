// OBJ reader: every corner form, relative indices, polygons, colours, the
// normal policy (and the direction of the normals the crease rule then
// gives: each face's own where faces meet at a crease, a flat quad's plane
// normal, outward on a closed sphere), what is dropped and counted, and the
// refusals with their messages (file, line, text found).
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "common/crease_normals.h"

#include "input/mesh_reader.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::errorOf;
using test::TempDir;

const char* const kSquare =
    "v 0 0 0\n"
    "v 1 0 0\n"
    "v 1 1 0\n"
    "v 0 1 0\n";

// The unit normal of triangle t, by its winding (counter-clockwise seen from
// the side it points to).
glm::dvec3 faceNormal(const Mesh& mesh, std::size_t t) {
  const glm::dvec3& a = mesh.positions[mesh.indices[3 * t]];
  const glm::dvec3& b = mesh.positions[mesh.indices[3 * t + 1]];
  const glm::dvec3& c = mesh.positions[mesh.indices[3 * t + 2]];
  return glm::normalize(glm::cross(b - a, c - a));
}

TEST(ObjReader, ReadsAllCornerForms) {
  TempDir dir;
  const std::string path = dir.write("forms.obj", std::string(kSquare) +
                                                      "v 0 0 1\n"
                                                      "vt 0 0\nvt 1 0\nvt 1 1\n"
                                                      "vn 0 0 1\n"
                                                      "f 1 2 3\n"
                                                      "f 1/1 3/3 4/2\n"
                                                      "f 1//1 2//1 5//1\n"
                                                      "f 2/1/1 3/2/1 5/3/1\n");
  ReadReport report;
  const Mesh mesh = readObj(path, &report);
  ASSERT_EQ(mesh.triangleCount(), 4u);
  EXPECT_EQ(report.triangles, 4u);
  EXPECT_EQ(mesh.vertexCount(), 5u);
  const std::vector<std::uint32_t> expected = {0, 1, 2, 0, 2, 3, 0, 1, 4, 1, 2, 4};
  EXPECT_EQ(mesh.indices, expected);
  // Corners without a normal make the file normals unusable: none kept, and
  // the crease rule (what loadScene applies) gives the z = 0 square +z.
  // Its faces meet the other two at 45 and 90 degrees, and those two meet at
  // 90, all beyond the default crease angle: every corner has its own face's
  // normal, on the side its winding faces (a flipped or arbitrary one fails).
  ASSERT_FALSE(mesh.hasNormals());
  Mesh lit = mesh;
  applyCreaseNormals(lit);
  for (std::size_t k = 0; k < 6; ++k) EXPECT_EQ(lit.normals[lit.indices[k]], glm::vec3(0, 0, 1)) << "corner " << k;
  for (std::size_t t = 0; t < lit.triangleCount(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = lit.indices[3 * t + k];
      EXPECT_GT(glm::dot(glm::dvec3(lit.normals[v]), faceNormal(lit, t)), 1.0 - 1e-6)
          << "triangle " << t << " corner " << k;
    }
  }
  EXPECT_FALSE(mesh.hasColors());
  EXPECT_EQ(report.polygons_split, 0u);
  EXPECT_EQ(report.degenerate_dropped + report.bad_index_dropped + report.non_finite_dropped, 0u);
}

TEST(ObjReader, NegativeIndicesAreRelative) {
  TempDir dir;
  const std::string path = dir.write("neg.obj", std::string(kSquare) +
                                                    "f -4 -3 -2\n"
                                                    "v 5 5 5\n"
                                                    "f -5 -3 -1\n");
  const Mesh mesh = readObj(path);
  // -5 -3 -1 after five vertices: the 1st, 3rd and 5th. The unused 4th is
  // removed, so the 5th becomes index 3.
  const std::vector<std::uint32_t> expected = {0, 1, 2, 0, 2, 3};
  EXPECT_EQ(mesh.indices, expected);
  EXPECT_EQ(mesh.vertexCount(), 4u);
  EXPECT_EQ(mesh.positions[3], glm::dvec3(5, 5, 5));
}

TEST(ObjReader, FanTriangulatesPolygons) {
  TempDir dir;
  const std::string path = dir.write("poly.obj", std::string(kSquare) +
                                                     "v 0.5 1.5 0\n"
                                                     "f 1 2 3 4\n"
                                                     "f 1 2 3 5 4\n");
  ReadReport report;
  const Mesh mesh = readObj(path, &report);
  const std::vector<std::uint32_t> expected = {0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 4, 0, 4, 3};
  EXPECT_EQ(mesh.indices, expected);
  EXPECT_EQ(report.polygons_split, 2u);
  EXPECT_EQ(report.triangles, 5u);
}

TEST(ObjReader, ConsistentNormalsAreKeptAndNormalised) {
  TempDir dir;
  const std::string path = dir.write("normals.obj", std::string(kSquare) +
                                                        "vn 0 0 2\n"
                                                        "vn 0 0 1\n"
                                                        "f 1//1 2//1 3//1\n"
                                                        "f 1//1 3//2 4//2\n");  // 3: same value
  const Mesh mesh = readObj(path);
  ASSERT_TRUE(mesh.hasNormals());
  for (const glm::vec3& n : mesh.normals) EXPECT_EQ(n, glm::vec3(0, 0, 1));
}

TEST(ObjReader, ConflictingNormalsAreLeftToTheCreaseRule) {
  TempDir dir;
  // Vertex 1 is given two different normals: the file's are ignored.
  const std::string path = dir.write("conflict.obj", std::string(kSquare) +
                                                         "vn 1 0 0\n"
                                                         "vn 0 1 0\n"
                                                         "f 1//1 2//1 3//1\n"
                                                         "f 1//2 3//1 4//1\n");
  Mesh mesh = readObj(path);
  ASSERT_FALSE(mesh.hasNormals());
  applyCreaseNormals(mesh);
  for (const glm::vec3& n : mesh.normals) {
    EXPECT_EQ(n, glm::vec3(0, 0, 1));  // the faces of the z = 0 square
  }
}

// The normals a mesh read without them gets from the crease rule (what
// loadScene applies) follow the file's winding: a flat quad not aligned with
// any axis, in the plane with normal (1, 2, 2) / 3 and wound
// counter-clockwise seen from that side, has that normal at every vertex,
// not its opposite or another axis.
TEST(ObjReader, NormalsOfATiltedQuadWithoutThemAreItsPlaneNormal) {
  TempDir dir;
  const glm::dvec3 u = glm::normalize(glm::dvec3(2, -1, 0));  // two directions in the plane
  const glm::dvec3 w = glm::cross(glm::dvec3(1, 2, 2) / 3.0, u);
  const glm::dvec3 o{5, -3, 2};
  std::string text;
  for (const glm::dvec3& p : {o, o + 2.0 * u, o + 2.0 * u + w, o + w}) {
    text += "v " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  }
  text += "f 1 2 3\nf 1 3 4\n";
  Mesh mesh = readObj(dir.write("tilted.obj", text));
  ASSERT_FALSE(mesh.hasNormals());
  applyCreaseNormals(mesh);
  ASSERT_EQ(mesh.normals.size(), 4u);
  for (const glm::vec3& n : mesh.normals) {
    EXPECT_GT(glm::dot(glm::dvec3(n), glm::dvec3(1, 2, 2) / 3.0), 1.0 - 1e-5) << n.x << " " << n.y << " " << n.z;
  }
}

// A closed sphere without normals (12 rings of 24 quads, 15 degrees between
// neighbouring faces, wound counter-clockwise seen from outside): the crease
// rule keeps it smooth (no vertex split) and its normals point outward, each
// within 3 degrees of its vertex's radial direction (area- and
// angle-weighted normals are up to 1.1 degrees off it, area-weighted 2.6; a
// face's own normal up to 10.5, a flipped one 180).
TEST(ObjReader, NormalsOfAClosedSphereWithoutThemPointOutward) {
  TempDir dir;
  const glm::dvec3 center{0.5, -2.0, 7.0};
  const double radius = 3.0, pi = 3.14159265358979;
  const int rings = 12, around = 24;
  std::string text;
  const auto vertex = [&](const glm::dvec3& p) {
    text += "v " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  };
  vertex(center - glm::dvec3(0, 0, radius));
  for (int k = 1; k < rings; ++k) {
    const double lat = -pi / 2 + pi * k / rings;
    for (int i = 0; i < around; ++i) {
      const double lon = 2 * pi * i / around;
      vertex(center + radius * glm::dvec3(std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)));
    }
  }
  vertex(center + glm::dvec3(0, 0, radius));
  const int top = 2 + (rings - 1) * around;  // OBJ numbers from 1
  const auto ring = [&](int k, int i) { return std::to_string(2 + (k - 1) * around + i % around); };
  const auto face = [&](const std::string& a, const std::string& b, const std::string& c) {
    text += "f " + a + " " + b + " " + c + "\n";
  };
  for (int i = 0; i < around; ++i) {
    face("1", ring(1, i + 1), ring(1, i));
    face(std::to_string(top), ring(rings - 1, i), ring(rings - 1, i + 1));
    for (int k = 1; k + 1 < rings; ++k) {
      face(ring(k, i), ring(k, i + 1), ring(k + 1, i + 1));
      face(ring(k, i), ring(k + 1, i + 1), ring(k + 1, i));
    }
  }
  Mesh mesh = readObj(dir.write("sphere.obj", text));
  ASSERT_EQ(mesh.triangleCount(), static_cast<std::size_t>(2 * around * (rings - 1)));
  ASSERT_FALSE(mesh.hasNormals());
  const std::size_t vertices = mesh.vertexCount();
  applyCreaseNormals(mesh);
  EXPECT_EQ(mesh.vertexCount(), vertices) << "the crease rule split a vertex of the smooth sphere";
  ASSERT_EQ(mesh.normals.size(), mesh.vertexCount());
  const double min_dot = std::cos(3.0 * pi / 180.0);
  double worst = 1.0;
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    worst = std::min(worst, glm::dot(glm::dvec3(mesh.normals[v]), glm::normalize(mesh.positions[v] - center)));
  }
  EXPECT_GT(worst, min_dot) << "a normal is " << std::acos(std::min(worst, 1.0)) * 180.0 / pi
                            << " degrees from its vertex's outward radial direction";
}

TEST(ObjReader, NoNormalsInFileLeavesNone) {
  TempDir dir;
  const Mesh mesh = readObj(dir.write("plain.obj", std::string(kSquare) + "f 1 2 3\n"));
  EXPECT_FALSE(mesh.hasNormals());
}

TEST(ObjReader, VertexColours) {
  TempDir dir;
  const std::string path = dir.write("colours.obj",
                                     "v 0 0 0 1 0 0\n"
                                     "v 1 0 0 0 1 0\n"
                                     "v 1 1 0 0.5 0.5 1\n"
                                     "f 1 2 3\n");
  const Mesh mesh = readObj(path);
  ASSERT_TRUE(mesh.hasColors());
  EXPECT_EQ(mesh.colors[0].r, 255);
  EXPECT_EQ(mesh.colors[0].g, 0);
  EXPECT_EQ(mesh.colors[1].g, 255);
  EXPECT_EQ(mesh.colors[2].r, 128);
  EXPECT_EQ(mesh.colors[2].b, 255);
  EXPECT_EQ(mesh.colors[2].a, 255);
}

TEST(ObjReader, ColoursOnlyWhenEveryVertexHasThem) {
  TempDir dir;
  const std::string path = dir.write("some.obj",
                                     "v 0 0 0 1 0 0\n"
                                     "v 1 0 0\n"
                                     "v 1 1 0 0.5 0.5 1\n"
                                     "f 1 2 3\n");
  EXPECT_FALSE(readObj(path).hasColors());
}

TEST(ObjReader, SkipsOtherStatementsCommentsAndCrLf) {
  TempDir dir;
  const std::string path = dir.write("skip.obj",
                                     "# comment\r\n"
                                     "mtllib x.mtl\r\n"
                                     "o thing\r\n"
                                     "g group\r\n"
                                     "s 1\r\n"
                                     "usemtl red\r\n"
                                     "v 0 0 0 # trailing comment\r\n"
                                     "v 1 0 0\r\n"
                                     "v 1 1 \\\r\n"
                                     "  0\r\n"
                                     "v 0 1 0\r\n"
                                     "vp 0.5\r\n"
                                     "cstype bezier\r\n"
                                     "l 1 2\r\n"
                                     "p 1\r\n"
                                     "\r\n"
                                     "f 1 2 3\r\n"
                                     "f\t1\t3\t4");  // no final newline
  const Mesh mesh = readObj(path);
  EXPECT_EQ(mesh.triangleCount(), 2u);
  EXPECT_EQ(mesh.positions[2], glm::dvec3(1, 1, 0));
}

TEST(ObjReader, DropsAndCountsBadTriangles) {
  TempDir dir;
  const std::string path = dir.write("bad.obj", std::string(kSquare) +
                                                    "v nan 0 0\n"
                                                    "v 2 2 inf\n"
                                                    "f 1 2 3\n"   // kept
                                                    "f 1 1 2\n"   // repeated corner
                                                    "f 1 2 9\n"   // out of range
                                                    "f 0 1 2\n"   // 0 is no index
                                                    "f 1 2 -9\n"  // before the first vertex
                                                    "f 1 2 5\n"   // NaN vertex
                                                    "f 6 2 3\n"   // inf vertex
                                                    "f 1 2\n");   // too few corners
  ReadReport report;
  const Mesh mesh = readObj(path, &report);
  EXPECT_EQ(report.triangles, 1u);
  EXPECT_EQ(report.degenerate_dropped, 2u);
  EXPECT_EQ(report.bad_index_dropped, 3u);
  EXPECT_EQ(report.non_finite_dropped, 2u);
  // Only the vertices of the kept triangle remain, so no NaN is left behind.
  EXPECT_EQ(mesh.vertexCount(), 3u);
  EXPECT_NE(report.summary().find("3 with an index out of range"), std::string::npos) << report.summary();
}

TEST(ObjReader, MalformedNumberNamesFileLineAndText) {
  TempDir dir;
  const std::string path = dir.write("num.obj", "v 0 0 0\nv 1 0 0\nv 1.0 abc 3\nf 1 2 3\n");
  const std::string msg = errorOf([&] { readObj(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'abc'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("y coordinate"), std::string::npos) << msg;
}

TEST(ObjReader, MalformedFaceAndVertexArity) {
  TempDir dir;
  const std::string face = dir.write("face.obj", std::string(kSquare) + "f 1 2 x3\n");
  std::string msg = errorOf([&] { readObj(face); });
  EXPECT_NE(msg.find("line 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'x3'"), std::string::npos) << msg;

  const std::string arity = dir.write("arity.obj", "v 1 2\n");
  msg = errorOf([&] { readObj(arity); });
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found 2"), std::string::npos) << msg;

  const std::string plus = dir.write("plus.obj", "v 1 +-2 3\n");
  msg = errorOf([&] { readObj(plus); });
  EXPECT_NE(msg.find("'+-2'"), std::string::npos) << msg;
}

TEST(ObjReader, NoFacesIsRefused) {
  TempDir dir;
  const std::string path = dir.write("points.obj", kSquare);
  const std::string msg = errorOf([&] { readObj(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("no faces"), std::string::npos) << msg;
}

TEST(ObjReader, NothingUsableIsRefused) {
  TempDir dir;
  const std::string path = dir.write("allbad.obj", std::string(kSquare) + "f 1 1 2\nf 1 2 7\n");
  const std::string msg = errorOf([&] { readObj(path); });
  EXPECT_NE(msg.find("no usable triangles"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1 degenerate"), std::string::npos) << msg;
}

TEST(ObjReader, MissingFileNamesPathAndReason) {
  TempDir dir;
  const std::string path = dir.path("absent.obj");
  const std::string msg = errorOf([&] { readObj(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
}

TEST(ObjReader, DirectoryAndDeviceAreRefused) {
  TempDir dir;
  const std::string msg = errorOf([&] { readObj(dir.path("")); });
  EXPECT_NE(msg.find("Is a directory"), std::string::npos) << msg;
  // A character device has no known size; it reads as an empty file.
  EXPECT_NE(errorOf([&] { readObj("/dev/null"); }).find("no faces"), std::string::npos);
}

TEST(ObjReader, LongFileStreamsAcrossBufferRefills) {
  // Lines straddle the 1 MiB buffer; counts must still come out exact.
  TempDir dir;
  std::string text;
  const int n = 60000;
  for (int i = 0; i < n; ++i) {
    text += "v " + std::to_string(i) + ".125 " + std::to_string(i % 7) + " 0.000000001\n";
  }
  for (int i = 1; i + 2 <= n; i += 3) {
    text += "f " + std::to_string(i) + " " + std::to_string(i + 1) + " " + std::to_string(i + 2) + "\n";
  }
  const Mesh mesh = readObj(dir.write("long.obj", text));
  EXPECT_EQ(mesh.triangleCount(), static_cast<std::size_t>(n / 3));
  EXPECT_EQ(mesh.positions[n - 1].x, (n - 1) + 0.125);
}

}  // namespace
}  // namespace tessera
