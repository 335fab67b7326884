// What the renderers do with back faces (triangles wound clockwise on the
// screen), and what one frame measured of them. Both renderers (SceneRenderer,
// NodeRenderer) take the same setting, so the in-memory and the out-of-core
// paths give the same image of the same triangles.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace tessera {

enum class BackFaces {
  // Both sides drawn: right for any data.
  kDraw,
  // Culled (GL_CULL_FACE): right for closed surfaces wound counter-clockwise
  // seen from outside; the rasterizer skips every triangle facing away.
  kCull,
  // Culled while a measurement says culling hides next to nothing. Each
  // frame ends with a back pass that rasterizes back faces only, where they
  // are nearer than the front faces drawn before, and marks the pixels they
  // cover (alpha 0): exactly the pixels that culling changes. On the first
  // frame the pass covers everything drawn; after it, one slice of the
  // geometry in turn (the chunks or nodes whose index is the frame number
  // modulo kBackFaceProbeSlices), so every part is probed once in that many
  // frames at a steady cost. When a probe finds more than
  // kBackFaceVisibleShare of the tile (a slice: summed with the last count
  // of every other slice), the pass covers everything and draws the back
  // faces (front pass plus back pass is the image of drawing both sides) on
  // every frame until kBackFaceCalmFrames frames in a row find no more than
  // that. A probe that finds less only counts: the image of a camera is the
  // same whatever the frame's slice.
  kAuto,
};

constexpr int kBackFaceProbeSlices = 8;
// A probe "finds back faces" when they are the nearest surface in more than
// this share of the tile's pixels. Measured on the 20M plant (2x2 of
// 1280x1024, 40 frames of each path, drawing everything at the finest
// level): at most 0.028% of a tile's pixels (median 0.004% inside, 0.010%
// outside) show back faces.
constexpr double kBackFaceVisibleShare = 1e-3;
constexpr int kBackFaceCalmFrames = 8;

const char* backFacesName(BackFaces mode);  // "draw", "cull", "auto"
std::optional<BackFaces> parseBackFaces(std::string_view name);
// One line for the server's report of its choices: what `mode` does, and why.
std::string backFacesChoice(BackFaces mode);

// One frame's back faces, for the statistics.
struct BackFaceFrame {
  bool back_pass = false;    // the frame ended with a back pass (kAuto)
  bool whole = false;        // the pass covered everything drawn (else one probe slice)
  bool shown = false;        // it drew the back faces (else it only counted them)
  bool found = false;        // more than kBackFaceVisibleShare: the next frames draw them
  std::uint64_t pixels = 0;  // pixels where a back face is the nearest surface (back_pass only)
};

}  // namespace tessera
