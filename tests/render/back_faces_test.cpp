// kAuto's rule for renderers whose probe sees the whole tile
// (WholeTileBackFaces, render/back_faces.h): which frames probe, what each
// frame draws (culled or both sides, always once) and its figures, against
// the thresholds the GL back pass uses. No GL: the draws are recorded.
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "render/back_faces.h"

namespace tessera {
namespace {

constexpr std::uint64_t kTilePixels = 100000;  // found: more than 100 pixels
constexpr std::uint64_t kFound = 101, kFew = 100;

// One frame through `rule`, its draws as a string ("c": culled, "d": both
// sides) and `pixels` the count every draw returns (a tracer counts the
// back faces nearest in a pixel whether it culls or draws them).
std::string frame(WholeTileBackFaces& rule, std::uint64_t pixels, BackFaceFrame* figures = nullptr) {
  std::string draws;
  const BackFaceFrame f = rule.drawFrame([&](bool cull) {
    draws += cull ? "c" : "d";
    return pixels;
  });
  if (figures) *figures = f;
  return draws;
}

TEST(WholeTileBackFacesTest, DrawAndCullDrawAsAskedAndProbeNothing) {
  WholeTileBackFaces rule;
  rule.set(BackFaces::kDraw, kTilePixels);
  BackFaceFrame f;
  EXPECT_EQ(frame(rule, kFound, &f), "d");
  EXPECT_FALSE(f.back_pass);
  rule.set(BackFaces::kCull, kTilePixels);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(frame(rule, kFound, &f), "c") << "frame " << i;
  EXPECT_FALSE(f.back_pass);
}

TEST(WholeTileBackFacesTest, CulledViewsAreProbedWholeOnceInEightFrames) {
  WholeTileBackFaces rule;
  rule.set(BackFaces::kAuto, kTilePixels);
  for (int i = 0; i < 3 * kBackFaceProbeSlices; ++i) {
    BackFaceFrame f;
    const std::string draws = frame(rule, 0, &f);
    EXPECT_EQ(draws, "c") << "frame " << i;
    if (i % kBackFaceProbeSlices == 0) {
      EXPECT_TRUE(f.back_pass && f.whole && !f.shown && !f.found) << "frame " << i;
      EXPECT_EQ(f.pixels, 0u);
    } else {
      EXPECT_FALSE(f.back_pass) << "frame " << i;
    }
  }
}

TEST(WholeTileBackFacesTest, AFewBackFacesAreCountedAndTheImageStaysCulled) {
  WholeTileBackFaces rule;
  rule.set(BackFaces::kAuto, kTilePixels);
  BackFaceFrame f;
  EXPECT_EQ(frame(rule, kFew, &f), "c");  // the probe is the culled image's trace
  EXPECT_TRUE(f.back_pass && !f.shown && !f.found);
  EXPECT_EQ(f.pixels, kFew);
  EXPECT_EQ(frame(rule, kFew), "c");
}

TEST(WholeTileBackFacesTest, FoundBackFacesAreDrawnUntilEightProbesInARowFindNoMore) {
  WholeTileBackFaces rule;
  rule.set(BackFaces::kAuto, kTilePixels);
  BackFaceFrame f;
  // As GL's first frame: found, but shown from the next frame on.
  EXPECT_EQ(frame(rule, kFound, &f), "c");
  EXPECT_TRUE(f.found && !f.shown);
  EXPECT_EQ(frame(rule, kFound, &f), "d");  // frame 1: drawn, and still found
  EXPECT_TRUE(f.back_pass && f.whole && f.shown && f.found);
  for (int i = 0; i < kBackFaceCalmFrames; ++i) {  // frames 2..9: drawn, finding none
    EXPECT_EQ(frame(rule, 0, &f), "d") << "calm frame " << i;
    EXPECT_TRUE(f.shown && !f.found) << "calm frame " << i;
  }
  // Frame 10: culled again; the next probe is frame 16's.
  for (int i = 10; i < 16; ++i) EXPECT_EQ(frame(rule, kFound), "c") << "frame " << i;
  EXPECT_EQ(frame(rule, kFound, &f), "c");
  EXPECT_TRUE(f.back_pass && f.found);
  // set() starts the schedule again: frame 0 probes (culled), frame 1 not.
  rule.set(BackFaces::kAuto, kTilePixels);
  EXPECT_EQ(frame(rule, 0, &f), "c");
  EXPECT_TRUE(f.back_pass);
  EXPECT_EQ(frame(rule, 0, &f), "c");
  EXPECT_FALSE(f.back_pass);
}

TEST(WholeTileBackFacesTest, TheChoiceLineNamesTheRule) {
  const std::string line = wholeTileBackFacesChoice(BackFaces::kAuto);
  EXPECT_NE(line.find("at most 0.10% of the tile's pixels"), std::string::npos) << line;
  EXPECT_NE(line.find("every 8th frame"), std::string::npos) << line;
  EXPECT_EQ(wholeTileBackFacesChoice(BackFaces::kCull), backFacesChoice(BackFaces::kCull));
}

}  // namespace
}  // namespace tessera
