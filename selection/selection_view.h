// What one selection looks through: the camera, the frustum it culls against
// (a tile's own sub-frustum) and the pixel density it chooses levels of detail
// from (the whole wall's, DESIGN invariant 1).
#pragma once

#include "common/camera.h"
#include "common/wall.h"

namespace tessera::selection {

struct SelectionView {
  Camera camera;                      // world metres, double precision
  Frustum frustum;                    // camera space; used for culling and for the priority rays only
  double pixels_per_radian = 1000.0;  // used for the level of detail only: the whole wall's
  // The sparse rays that estimate visibility priorities (iWalk, seeds/000
  // ch. 4.3.1) form a ray_columns x ray_rows grid over `frustum`'s window,
  // one ray through the centre of each cell. 0 x 0: no rays.
  int ray_columns = 0;
  int ray_rows = 0;
};

// Pixels per radian of the whole wall at the centre of its view, i.e. its
// focal length in pixels: wallHeightPx / (2 tan(fov_y / 2)), or the same
// along the width when that is larger (pixels are square within the 1% the
// wall configuration allows). A function of the wall and the camera's field
// of view only, so it is the same on every tile. Off the view axis a flat
// screen magnifies by up to 1/cos^2 of the angle from the axis; like Guthe et
// al. the selection does not correct for that.
double wallPixelsPerRadian(const WallConfig& wall, const Camera& camera);

// The view of one tile: its sub-frustum (tileFrustum()), the wall's pixel
// density, and a ray grid of about `ray_fraction` of the tile's pixels
// (0.001 is iWalk's 0.1%; at least one ray when ray_fraction > 0) shaped like
// the tile.
SelectionView tileView(const WallConfig& wall, const Camera& camera, int tile, double ray_fraction = 0.001);

// The same for the whole wall as one image (the reference renderer's view).
SelectionView wallView(const WallConfig& wall, const Camera& camera, double ray_fraction = 0.001);

}  // namespace tessera::selection
