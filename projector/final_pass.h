// A tile's final pass: from the tile's picture, the image its projector
// shows. In order: the edge blend in linear light (the wall's "blend", from
// the areas of its tiles; or the tile's blend mask instead), the warp, and
// nothing else. Made once per tile from the wall file, applied to each frame
// on the CPU, so GL and ray-traced tiles alike show it and captures keep it.
//
// The blend: where the tile's share of the light is w (projector/blend.h)
// and c a pixel's value in 0..1, the projector shows
//   (w c^gamma + w (N - n) black_lift)^(1/gamma),
// with n the tiles over that pixel and N the most over any point of the wall:
// summed in light over the projectors at a point, c^gamma plus the black the
// overlaps add, the same everywhere. Shares are taken in 4096ths, one table of
// 256 values for each share and n in use. A blend mask multiplies the pixels'
// values as they are, as calibration tools' masks are meant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/image.h"
#include "common/wall.h"
#include "projector/warp.h"

namespace tessera {

// Whether some tile of `wall` may have a final pass: the wall blends, or a
// tile has a blend mask or a warp. From the file alone, the same on every rank.
bool wallHasFinalPasses(const WallConfig& wall);

class FinalPass {
 public:
  // Prepares `tile`'s pass; reads its blend mask and warp grid if it has
  // them. False with `error` naming the file and the reason.
  bool init(const WallConfig& wall, int tile, std::string& error);
  // Whether the pass changes anything: a blend over some overlap or a lifted
  // black, a mask, a warp that is not the identity.
  bool active() const { return !lut_of_pixel_.empty() || !warp_.identity || mask_.width > 0; }
  // What the projector shows for `picture` (the tile's size).
  RgbImage apply(const RgbImage& picture) const;
  // One line for the start-up log: what the pass does, e.g. "blend over
  // 18% of the pixels (curve 2, gamma 2.2), warp by a homography".
  const std::string& description() const { return description_; }

 private:
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> tables_;         // 256 values per table; table 0 the identity
  std::vector<std::uint16_t> lut_of_pixel_;  // per pixel; empty: no blend
  WarpMap warp_;
  RgbImage mask_;
  std::string description_;
};

}  // namespace tessera
