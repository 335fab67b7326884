// What the renderers do with back faces (triangles wound clockwise on the
// screen), and what one frame measured of them. Every renderer takes the same
// setting (the GL ones, SceneRenderer and NodeRenderer, and the ray-traced
// tiles through WholeTileBackFaces), so the in-memory and the out-of-core
// paths, rasterized or traced, give the same image of the same triangles.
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
// The same line for a renderer that follows WholeTileBackFaces.
std::string wholeTileBackFacesChoice(BackFaces mode);

// One frame's back faces, for the statistics.
struct BackFaceFrame {
  bool back_pass = false;    // the frame ended with a back pass (kAuto)
  bool whole = false;        // the pass covered everything drawn (else one probe slice)
  bool shown = false;        // it drew the back faces (else it only counted them)
  bool found = false;        // more than kBackFaceVisibleShare: the next frames draw them
  std::uint64_t pixels = 0;  // pixels where a back face is the nearest surface (back_pass only)
};

// kAuto for a renderer whose probe sees the whole tile in one go: the ray
// tracer, where one trace with both sides drawn finds the nearest surface of
// every pixel and so counts the pixels whose nearest surface is a back face,
// exactly the pixels GL's back pass marks. The same thresholds as the GL
// passes': more than kBackFaceVisibleShare of the tile's pixels is "found",
// and found back faces are drawn on every frame until kBackFaceCalmFrames
// probes in a row find no more. A probe covers the whole tile, so it runs on
// frame 0, then on every kBackFaceProbeSlices-th frame while back faces are
// culled (the whole view once in that many frames, as GL's slices probe all
// of the geometry), and on every frame while they are drawn. The trace that
// draws the frame counts them either way (culled: the pixels where a culled
// back face lay nearer than the surface shown), so a probe costs no second
// trace. kDraw and kCull draw as asked and probe nothing.
//
// Threads: one at a time, the renderer's.
class WholeTileBackFaces {
 public:
  // Starts the probe schedule again; `tile_pixels` sets what counts as found.
  void set(BackFaces mode, std::uint64_t tile_pixels);
  BackFaces mode() const { return mode_; }

  // Draws one frame through draw(bool cull), called once, which draws the
  // whole image with back faces culled (true) or drawn and returns the
  // pixels whose nearest surface is a back face (culled or drawn). Returns
  // the frame's figures.
  template <typename Draw>
  BackFaceFrame drawFrame(Draw&& draw) {
    if (mode_ != BackFaces::kAuto) {
      draw(mode_ == BackFaces::kCull);
      return {};
    }
    const bool probe = probes();
    const std::uint64_t pixels = draw(!shows());
    return endFrame(probe, pixels);
  }

 private:
  bool shows() const { return calm_left_ > 0; }
  bool probes() const { return shows() || frame_ % kBackFaceProbeSlices == 0; }
  BackFaceFrame endFrame(bool probed, std::uint64_t pixels);

  BackFaces mode_ = BackFaces::kDraw;
  std::uint64_t found_pixels_ = 0;  // more than this is "back faces found"
  std::uint64_t frame_ = 0;
  int calm_left_ = 0;  // frames still drawn after the last probe that found back faces
};

}  // namespace tessera
