// Camera paths: parsing with line-numbered errors, interpolation through the
// keyframes, and the shipped paths.
#include <cmath>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "common/camera_path.h"
#include "common/wall.h"

namespace tessera {
namespace {

const char* kPath =
    "# test path\n"
    "0   0 0 0   0 10 0   0 0 1   50\n"
    "\n"
    "1   10 0 0  10 10 0  0 0 1   60  # trailing comment\n"
    "2   20 0 0  20 10 0  0 0 1   70\n";

TEST(CameraPath, PassesThroughKeyframes) {
  const CameraPath p = CameraPath::parse(kPath, "t.path");
  ASSERT_EQ(p.keyframes().size(), 3u);
  EXPECT_DOUBLE_EQ(p.durationS(), 2.0);
  const Camera c = p.sample(1.0, 0.1, 100.0);
  EXPECT_NEAR(c.position.x, 10.0, 1e-12);
  EXPECT_NEAR(c.fov_y_rad, 60.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(glm::dot(c.forward(), glm::dvec3(0, 1, 0)), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(c.up(), glm::dvec3(0, 0, 1)), 1.0, 1e-12);
  EXPECT_EQ(c.near_m, 0.1);
  // Between keys: uniform motion stays uniform under Catmull-Rom.
  EXPECT_NEAR(p.sample(1.5, 0.1, 100.0).position.x, 15.0, 1e-9);
  // Clamped outside the path.
  EXPECT_NEAR(p.sample(-5.0, 0.1, 100.0).position.x, 0.0, 1e-12);
  EXPECT_NEAR(p.sample(9.0, 0.1, 100.0).position.x, 20.0, 1e-12);
}

TEST(CameraPath, TextRoundTrips) {
  const CameraPath p = CameraPath::parse(kPath, "t.path");
  const CameraPath q = CameraPath::parse(p.toText(), "again.path");
  ASSERT_EQ(q.keyframes().size(), 3u);
  EXPECT_EQ(q.keyframes()[2].eye.x, 20.0);
}

std::string refusal(const std::string& text) {
  try {
    CameraPath::parse(text, "bad.path");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(CameraPath, RefusesWithLineNumbers) {
  EXPECT_NE(refusal("0 0 0 0 0 1 0 0 0 1\n").find("bad.path:1: expected 11 numbers"), std::string::npos);
  EXPECT_NE(refusal("0 0 0 0 0 1 0 0 0 1 50\n0 1 0 0 1 1 0 0 0 1 50\n").find("bad.path:2: time"), std::string::npos);
  EXPECT_NE(refusal("0 0 0 0 0 1 0 0 0 1 abc\n").find("bad.path:1: \"abc\" is not a finite number"), std::string::npos);
  EXPECT_NE(refusal("0 0 0 0 0 0 1 0 0 1 50\n").find("up is zero or parallel"), std::string::npos);
  EXPECT_NE(refusal("0 0 0 0 0 1 0 0 0 1 180\n").find("fov_y_deg must be in (0, 180)"), std::string::npos);
  EXPECT_NE(refusal("# nothing\n").find("at least one keyframe"), std::string::npos);
}

TEST(CameraPath, ShippedPathsParse) {
  for (const char* name : {"plant_flythrough.path", "plant_orbit.path"}) {
    SCOPED_TRACE(name);
    const CameraPath p = CameraPath::load(std::string(TESSERA_SOURCE_DIR) + "/config/paths/" + name);
    EXPECT_GE(p.durationS(), 5.0);
  }
}

// Generated keyframes obey the rules of a parsed file and say which one broke them.
TEST(CameraPath, FromKeyframesChecksLikeParse) {
  Keyframe a;
  a.time_s = 0.0, a.eye = {0, 0, 5}, a.target = {0, 0, 0}, a.up = {0, 1, 0};
  Keyframe b = a;
  b.time_s = 1.0, b.eye = {5, 0, 0};
  const CameraPath ok = CameraPath::fromKeyframes({a, b}, "orbit");
  EXPECT_EQ(ok.keyframes().size(), 2u);
  EXPECT_EQ(CameraPath::parse(ok.toText(), "again").keyframes()[1].eye, b.eye);
  auto why = [](std::vector<Keyframe> keys) {
    try {
      CameraPath::fromKeyframes(std::move(keys), "orbit");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  Keyframe late = b;
  late.time_s = 0.0;
  EXPECT_NE(why({a, late}).find("orbit: keyframe 1: time 0 must be greater"), std::string::npos);
  Keyframe far = b;
  far.eye.x = 2e12;
  EXPECT_NE(why({a, far}).find("orbit: keyframe 1: 2000000000000 is not a finite number within +-1e12"),
            std::string::npos);
  Keyframe nan = a;
  nan.target.y = std::nan("");
  EXPECT_NE(why({nan}).find("keyframe 0: nan"), std::string::npos);
  Keyframe same = a;
  same.target = same.eye;
  EXPECT_NE(why({same}).find("eye and target coincide"), std::string::npos);
  Keyframe parallel = a;
  parallel.up = {0, 0, 1};
  EXPECT_NE(why({parallel}).find("up is zero or parallel"), std::string::npos);
  EXPECT_NE(why({}).find("at least one keyframe"), std::string::npos);
}

}  // namespace
}  // namespace tessera
