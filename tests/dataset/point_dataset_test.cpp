// Point datasets (dataset/point_payload.h and the point flags of the
// hierarchy): payload round trips against the values put in (quantization
// and half-float steps stated), the header's point block, and refusals of
// hostile bytes that name the offset and the reason.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <meshoptimizer.h>
#include <glm/geometric.hpp>

#include "dataset/dataset_reader.h"
#include "dataset/dataset_writer.h"
#include "dataset/point_payload.h"
#include "dataset_test_util.h"

namespace tessera::dataset {
namespace {

struct Cloud {
  std::vector<glm::dvec3> positions;
  std::vector<float> radii, weights, scalars;
  std::vector<glm::vec3> normals;
  std::vector<Rgba8> colors;
  PointView view() const {
    return {positions.data(),
            positions.size(),
            radii.data(),
            weights.data(),
            normals.empty() ? nullptr : normals.data(),
            colors.empty() ? nullptr : colors.data(),
            scalars.empty() ? nullptr : scalars.data()};
  }
};

Cloud cloud(std::size_t n, const Box3& box) {
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(n);
    c.positions.push_back(box.min +
                          (box.max - box.min) * glm::dvec3(t, std::fmod(7.0 * t, 1.0), std::fmod(13.0 * t, 1.0)));
    c.radii.push_back(static_cast<float>(0.001 + 0.01 * t));
    c.weights.push_back(static_cast<float>(0.5 + t));
    c.scalars.push_back(static_cast<float>(-3.0 + 100.0 * t));
    c.normals.push_back(glm::normalize(glm::vec3(1.0f, static_cast<float>(t), -0.5f)));
    c.colors.push_back({static_cast<std::uint8_t>(i % 256), 7, 9, 255});
  }
  return c;
}

TEST(PointPayload, RoundTripsEveryAttributeWithinItsStoredPrecision) {
  const Box3 box{{1.0e6, -5.0, 2.0}, {1.0e6 + 4.0, -1.0, 3.0}};
  const Cloud c = cloud(5000, box);
  PointPayloadOptions options;
  options.keep_normals = options.keep_colors = options.keep_scalars = true;
  EncodedPayload encoded;
  std::string error;
  ASSERT_TRUE(encodePointPayload(c.view(), box, options, encoded, error)) << error;
  EXPECT_EQ(encoded.vertex_count, 5000u);
  EXPECT_EQ(encoded.triangle_count, 0u);
  PointExpectation expect{box, (box.min + box.max) * 0.5, 5000, true, true, true};
  NodePoints out;
  ASSERT_TRUE(decodePointPayload(encoded.bytes.data(), encoded.bytes.size(), expect, out, error)) << error;
  ASSERT_EQ(out.size(), 5000u);
  // The order is Morton order; each decoded point is matched by its scalar,
  // which is stored exactly and unique here.
  const double step = 4.0 / 65535.0;  // the box's largest extent over 16 bits
  for (std::size_t k = 0; k < out.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(std::lround((out.scalars[k] + 3.0) / 100.0 * 5000.0));
    ASSERT_LT(i, c.positions.size());
    ASSERT_EQ(out.scalars[k], c.scalars[i]);
    const glm::dvec3 p = glm::dvec3(out.positions[k]) + expect.origin;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(p[a], c.positions[i][a], step) << k;
    EXPECT_NEAR(out.radii[k], c.radii[i], c.radii[i] / 1024.0) << "half: 11 significant bits";
    EXPECT_NEAR(out.weights[k], c.weights[i], c.weights[i] / 1024.0);
    EXPECT_EQ(out.colors[k].r, c.colors[i].r);
    const glm::vec3 n = unpackNormal2101010(out.normals[k]);
    EXPECT_GT(glm::dot(n, c.normals[i]), 0.99f);
  }
}

TEST(PointPayload, HostileBytesAreRefusedWithTheirOffset) {
  const Box3 box{{0, 0, 0}, {1, 1, 1}};
  const Cloud c = cloud(300, box);
  PointPayloadOptions options;
  options.keep_scalars = true;
  EncodedPayload encoded;
  std::string error;
  ASSERT_TRUE(encodePointPayload(c.view(), box, options, encoded, error)) << error;
  const PointExpectation expect{box, {0.5, 0.5, 0.5}, 300, false, false, true};
  NodePoints out;
  auto refused = [&](std::vector<std::uint8_t> bytes, const std::string& expected) {
    std::string why;
    EXPECT_FALSE(decodePointPayload(bytes.data(), bytes.size(), expect, out, why));
    EXPECT_NE(why.find(expected), std::string::npos) << why;
  };
  refused({encoded.bytes.begin(), encoded.bytes.begin() + 20},
          "payload byte 20: point payload of 20 bytes ends inside");
  std::vector<std::uint8_t> b = encoded.bytes;
  b[0] = 45;  // 300 is 0x012c
  refused(b, "payload byte 0: point count 301, the hierarchy says 300");
  b = encoded.bytes;
  b[4] |= 1u << 7;
  refused(b, "payload byte 4: unknown point payload flags");
  b = encoded.bytes;
  b[4] |= kPayloadColors;
  refused(b, "differ from the dataset's");
  b = encoded.bytes;
  b[29] = 1;
  refused(b, "payload byte 28: reserved bytes are not zero");
  b = encoded.bytes;
  b.push_back(0);
  refused(b, "trailing bytes");
  // Every truncation is refused, none read past the end.
  for (std::size_t cut = 0; cut < encoded.bytes.size(); cut += 7) {
    std::string why;
    EXPECT_FALSE(decodePointPayload(encoded.bytes.data(), cut, expect, out, why)) << cut;
  }
  // Points outside the box and sizes that are not finite are refused when encoding.
  Cloud bad = c;
  bad.positions[3].x = 2.0;
  EXPECT_FALSE(encodePointPayload(bad.view(), box, options, encoded, error));
  EXPECT_NE(error.find("point 3 lies outside the node box"), std::string::npos) << error;
  bad = c;
  bad.radii[5] = std::nanf("");
  EXPECT_FALSE(encodePointPayload(bad.view(), box, options, encoded, error));
  EXPECT_NE(error.find("point 5 has a radius or weight"), std::string::npos) << error;
}

TEST(PointPayload, HalfFloatsDecodeExactly) {
  EXPECT_EQ(halfToFloat(0x3c00), 1.0f);
  EXPECT_EQ(halfToFloat(0xc000), -2.0f);
  EXPECT_EQ(halfToFloat(0x7bff), 65504.0f);
  EXPECT_EQ(halfToFloat(0x0001), std::ldexp(1.0f, -24));
  EXPECT_TRUE(std::isinf(halfToFloat(0x7c00)));
  EXPECT_TRUE(std::isnan(halfToFloat(0x7e00)));
  // meshoptimizer's conversion flushes what is under the smallest normal half
  // (6.1e-5) to 0: radii are stored relative to 1/256 of the node box.
  EXPECT_EQ(halfToFloat(meshopt_quantizeHalf(3.0e-5f)), 0.0f);
  for (float v : {0.1f, 7.0e-5f, 1234.5f, 0.75f}) {
    EXPECT_NEAR(halfToFloat(meshopt_quantizeHalf(v)), v, v / 1024.0f) << v;
  }
}

TEST(PointDataset, WrittenAndReadWithItsFlagsAndScalarRange) {
  test::ScratchDir dir;
  WriterOptions options;
  options.points = true;
  options.has_normals = false;
  options.has_colors = true;
  options.has_scalars = true;
  options.scattered = true;
  options.scalar_name = "density";
  DatasetWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir / "cloud.tess", options, error)) << error;
  const Box3 root_box{{0, 0, 0}, {2, 2, 2}}, child_box{{0, 0, 0}, {1, 1, 1}};
  const NodeId root = writer.addNode(kNoNode, root_box);
  const NodeId child = writer.addNode(root, child_box);
  Cloud fine = cloud(1000, child_box), coarse = cloud(10, root_box);
  fine.normals.clear(), coarse.normals.clear();
  ASSERT_TRUE(writer.addPointLevel(child, fine.view(), 0.0f, error)) << error;
  ASSERT_TRUE(writer.addPointLevel(root, coarse.view(), 0.5f, error)) << error;
  ASSERT_TRUE(writer.finish(error)) << error;

  DatasetReader reader;
  ASSERT_TRUE(reader.open(dir / "cloud.tess", error)) << error;
  const Hierarchy& h = reader.hierarchy();
  EXPECT_TRUE(h.isPoints() && h.hasScalars() && h.scattered() && h.hasColors() && !h.hasNormals());
  EXPECT_EQ(h.total_triangles, 1000u);  // the leaves' points
  EXPECT_EQ(h.scalar_min, -3.0f);
  EXPECT_FLOAT_EQ(h.scalar_max, fine.scalars.back());
  EXPECT_EQ(h.nodes[1].levels[0].vertex_count, 1000u);
  EXPECT_EQ(h.nodes[1].levels[0].triangle_count, 0u);
  NodePoints points;
  ASSERT_TRUE(reader.loadPointLevel(1, 0, points, error)) << error;
  EXPECT_EQ(points.size(), 1000u);
  NodeGeometry triangles;
  EXPECT_FALSE(reader.loadLevel(1, 0, triangles, error));
  EXPECT_NE(error.find("a point dataset's level holds points, not triangles"), std::string::npos) << error;

  // The point block sits after the 80-byte header: the pack sizes move by 16.
  std::vector<std::uint8_t> bytes = test::readFile(dir / "cloud.tess/hierarchy.tsh");
  EXPECT_EQ(bytes.size(), 80 + 16 + 8 * h.pack_bytes.size() + 408 * 2 + 12);
  float stored_min = 0.0f;
  std::memcpy(&stored_min, &bytes[80], 4);
  EXPECT_EQ(stored_min, -3.0f);
  Hierarchy hostile = h;
  hostile.scalar_min = 1.0e9f;  // above the max
  EXPECT_FALSE(validateHierarchy(hostile, "h.tsh", error));
  EXPECT_NE(error.find("h.tsh: byte 80: scalar range"), std::string::npos) << error;
  hostile = h;
  hostile.flags &= static_cast<std::uint16_t>(~kPoints);
  std::vector<std::uint8_t> encoded = encodeHierarchy(hostile);
  Hierarchy decoded;
  EXPECT_FALSE(decodeHierarchy(encoded.data(), encoded.size(), "h.tsh", decoded, error));
  EXPECT_NE(error.find("scalars and scattered (0x0018) need points (0x0004)"), std::string::npos) << error;
  hostile = h;
  hostile.nodes[1].levels[0].triangle_count = 3;
  EXPECT_FALSE(validateHierarchy(hostile, "h.tsh", error));
  EXPECT_NE(error.find("node 1 level 0: triangle count 3 in a point dataset (must be 0)"), std::string::npos) << error;
}

}  // namespace
}  // namespace tessera::dataset
