// Views for selection: the whole wall's focal length in pixels and a tile's
// sub-frustum with its sparse ray grid. Cost: O(1).
#include "selection/selection_view.h"

#include <algorithm>
#include <cmath>

namespace tessera::selection {
namespace {

void rayGrid(SelectionView& v, int width_px, int height_px, double ray_fraction) {
  if (!(ray_fraction > 0.0)) return;
  const double rays = std::max(1.0, ray_fraction * width_px * height_px);
  const double aspect = static_cast<double>(width_px) / height_px;
  v.ray_rows = std::max(1, static_cast<int>(std::lround(std::sqrt(rays / aspect))));
  v.ray_columns = std::max(1, static_cast<int>(std::lround(rays / v.ray_rows)));
}

}  // namespace

double wallPixelsPerRadian(const WallConfig& wall, const Camera& camera) {
  const Frustum f = wallFrustum(wall, camera);
  const double per_m_y = wall.wallHeightPx() / (f.top - f.bottom);
  const double per_m_x = wall.wallWidthPx() / (f.right - f.left);
  // The window lies on the plane z = -near, where a small angle of d radians
  // at the centre spans near * d metres.
  return std::max(per_m_x, per_m_y) * f.near_m;
}

SelectionView tileView(const WallConfig& wall, const Camera& camera, int tile, double ray_fraction) {
  SelectionView v;
  v.camera = camera;
  v.frustum = tileFrustum(wall, camera, tile);
  v.pixels_per_radian = wallPixelsPerRadian(wall, camera);
  rayGrid(v, wall.tile_width_px, wall.tile_height_px, ray_fraction);
  return v;
}

SelectionView wallView(const WallConfig& wall, const Camera& camera, double ray_fraction) {
  SelectionView v;
  v.camera = camera;
  v.frustum = wallFrustum(wall, camera);
  v.pixels_per_radian = wallPixelsPerRadian(wall, camera);
  rayGrid(v, wall.wallWidthPx(), wall.wallHeightPx(), ray_fraction);
  return v;
}

}  // namespace tessera::selection
