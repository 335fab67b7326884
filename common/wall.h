// A display wall as its users describe it, read from config/*.json: the
// physical rectangle, the grid of tiles, each tile's pixels, the bezels, and
// where each tile is shown. Also each tile's off-axis sub-frustum of the
// camera's whole-wall frustum.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/camera.h"

namespace tessera {

// Refused configuration. what() names the file, the JSON field and the valid
// values, e.g. `wall.json: tiles[2].column: 5 is out of range; valid 0..1`.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class DisplayMode { kHeadless, kWindow };

// Where one tile is shown. Window fields are only used for kWindow.
struct TileDisplay {
  DisplayMode mode = DisplayMode::kHeadless;
  int monitor = 0;              // GLFW monitor index
  int position_px[2] = {0, 0};  // window position on the desktop
  bool fullscreen = false;
};

// One tile: its cell in the grid (column 0 is the left, row 0 the top), the MPI
// rank that draws it, and its display.
struct TileConfig {
  int column = 0;
  int row = 0;
  int rank = 0;
  TileDisplay display;
};

// A tile's place on the wall as fractions of the wall's width and height,
// measured from the wall's bottom-left corner: u to the right, v upwards.
struct TileRect {
  double u0 = 0.0, u1 = 1.0, v0 = 0.0, v1 = 1.0;
};

struct WallConfig {
  std::string name;
  // Physical corners in metres (any frame; only the rectangle they span
  // matters for the frusta). bottom_right - bottom_left and top_left -
  // bottom_left must be perpendicular.
  glm::dvec3 bottom_left_m{0.0}, bottom_right_m{1.0, 0.0, 0.0}, top_left_m{0.0, 1.0, 0.0};
  int columns = 1;
  int rows = 1;
  int tile_width_px = 1280;
  int tile_height_px = 1024;
  double bezel_x_m = 0.0;         // gap between neighbouring columns (both mullions together)
  double bezel_y_m = 0.0;         // gap between neighbouring rows
  std::vector<TileConfig> tiles;  // indexed by rank: tiles[r].rank == r

  double widthM() const;
  double heightM() const;
  int tileCount() const { return static_cast<int>(tiles.size()); }
  // Index into `tiles` of the tile at (column,row), or -1.
  int tileAt(int column, int row) const;
  TileRect tileRect(int tile) const;
  // Pixel size of the whole wall when rendered at the tiles' pixel density,
  // bezels included (the reference renderer's full-resolution image).
  int wallWidthPx() const;
  int wallHeightPx() const;
  // Pixel position of a tile's top-left corner in that full wall image.
  int tileOffsetXPx(int tile) const;
  int tileOffsetYPx(int tile) const;
};

// Largest width or height of the whole wall's image (WallConfig::wallWidthPx,
// bezels included) that a configuration may ask for.
constexpr int kMaxWallImagePx = 1 << 24;

// Parses and validates. Throws ConfigError naming `source` (a file name) and
// the field. Checks: required fields present with the right types, positive
// grid and pixel sizes, non-negative bezels that leave room for the tiles,
// perpendicular corners spanning a finite rectangle, a whole-wall image of at
// most kMaxWallImagePx a side, every (column,row) in range and used exactly
// once (tiles never overlap), ranks a permutation of 0..n-1.
WallConfig parseWallConfig(const std::string& json_text, const std::string& source);
WallConfig loadWallConfig(const std::string& path);

// The camera's frustum for the whole wall: vertical field of view fov_y_rad,
// aspect = wall width / wall height (bezels included), symmetric.
Frustum wallFrustum(const WallConfig& wall, const Camera& camera);

// The off-axis part of wallFrustum() that `tile` covers, bezels excluded.
Frustum tileFrustum(const WallConfig& wall, const Camera& camera, int tile);

// The sub-frustum covering a pixel rectangle of the full wall image
// (x0,y0 top-left inclusive, x1,y1 exclusive), used by the reference renderer.
Frustum pixelRectFrustum(const WallConfig& wall, const Camera& camera, int x0, int y0, int x1, int y1);

}  // namespace tessera
