// The thumbnail factor chosen from the mosaic's size (common/thumbnail_factor.h):
// integer division of the wall's image by the mosaic view's, the tighter of
// the two directions. O(1).
#include "common/thumbnail_factor.h"

#include <algorithm>

namespace tessera {

void mosaicViewSize(const WallConfig& wall, int& width_px, int& height_px) {
  const double aspect = static_cast<double>(wall.wallWidthPx()) / wall.wallHeightPx();
  width_px = kMosaicViewWidthPx;
  height_px = static_cast<int>(kMosaicViewWidthPx / aspect);
  if (height_px > kMosaicViewHeightPx) {
    height_px = kMosaicViewHeightPx;
    width_px = static_cast<int>(kMosaicViewHeightPx * aspect);
  }
  width_px = std::max(width_px, 1);
  height_px = std::max(height_px, 1);
}

int autoThumbFactor(const WallConfig& wall) {
  int view_w = 0, view_h = 0;
  mosaicViewSize(wall, view_w, view_h);
  const int f = std::min(wall.wallWidthPx() / view_w, wall.wallHeightPx() / view_h);
  return std::clamp(f, 1, kMaxThumbFactor);
}

}  // namespace tessera
