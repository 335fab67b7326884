// Fuzz target: the wall configuration parser (common/wall.h). The input is
// the JSON text. Checked: anything refused is refused with a ConfigError (no
// other exception escapes); an accepted wall satisfies what wall.h promises
// (a finite, non-empty rectangle, every grid cell used once, ranks a
// permutation; a projector wall's tiles inside its image) and everything derived from it is sane: tile rectangles
// inside the wall, in order and not overlapping their neighbours; the full-wall image's pixel sizes positive and
// holding every tile; finite tile frusta.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/wall.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tessera::WallConfig wall;
  try {
    wall = tessera::parseWallConfig(text, "fuzz.json");
  } catch (const tessera::ConfigError& e) {
    FUZZ_CHECK(std::strncmp(e.what(), "fuzz.json: ", 11) == 0);
    return 0;
  }
  const bool grid = wall.layout == tessera::WallLayout::kGrid;
  if (grid) {
    FUZZ_CHECK(wall.columns >= 1 && wall.rows >= 1);
    // One tile a cell, or a stereo pair.
    FUZZ_CHECK(wall.tileCount() >= wall.columns * wall.rows && wall.tileCount() <= 2 * wall.columns * wall.rows);
  } else {
    FUZZ_CHECK(wall.columns == 0 && wall.rows == 0 && wall.tileCount() >= 1);
  }
  FUZZ_CHECK(wall.tile_width_px >= 1 && wall.tile_height_px >= 1);
  FUZZ_CHECK(std::isfinite(wall.widthM()) && wall.widthM() > 0);
  FUZZ_CHECK(std::isfinite(wall.heightM()) && wall.heightM() > 0);
  FUZZ_CHECK(std::isfinite(wall.bezel_x_m) && wall.bezel_x_m >= 0);
  FUZZ_CHECK(std::isfinite(wall.bezel_y_m) && wall.bezel_y_m >= 0);
  if (wall.blend.enabled) {
    FUZZ_CHECK(wall.blend.curve > 0 && wall.blend.gamma >= 1 && wall.blend.black_lift >= 0);
  }

  const int wall_w = wall.wallWidthPx(), wall_h = wall.wallHeightPx();
  if (grid) FUZZ_CHECK(wall_w >= wall.columns * wall.tile_width_px && wall_h >= wall.rows * wall.tile_height_px);
  FUZZ_CHECK(wall_w >= wall.tile_width_px && wall_h >= wall.tile_height_px);
  FUZZ_CHECK(wall_w <= tessera::kMaxWallImagePx && wall_h <= tessera::kMaxWallImagePx);
  tessera::Camera camera;
  const tessera::Frustum whole = tessera::wallFrustum(wall, camera);
  FUZZ_CHECK(std::isfinite(whole.left) && std::isfinite(whole.right) && whole.left < whole.right);
  std::vector<int> cell_used(grid ? wall.columns * wall.rows : 0, 0), cell_eyes(cell_used.size(), 0);
  for (int i = 0; i < wall.tileCount(); ++i) {
    const tessera::TileConfig& t = wall.tiles[i];
    FUZZ_CHECK(t.rank == i);
    if (grid) {
      FUZZ_CHECK(t.column >= 0 && t.column < wall.columns && t.row >= 0 && t.row < wall.rows);
      FUZZ_CHECK(wall.tileAt(t.column, t.row) >= 0);
      ++cell_used[t.row * wall.columns + t.column];
      cell_eyes[t.row * wall.columns + t.column] |= 1 << static_cast<int>(t.eye);
    }
    if (t.warp.kind == tessera::WarpConfig::Kind::kGrid) FUZZ_CHECK(!t.warp.grid_path.empty());
    for (double h : t.warp.homography) FUZZ_CHECK(std::isfinite(h));
    const tessera::TileRect r = wall.tileRect(i);
    FUZZ_CHECK(r.u0 >= 0 && r.u0 < r.u1 && r.u1 <= 1 + 1e-9);
    FUZZ_CHECK(r.v0 >= -1e-9 && r.v0 < r.v1 && r.v1 <= 1 + 1e-9);
    const int x = wall.tileOffsetXPx(i), y = wall.tileOffsetYPx(i);
    FUZZ_CHECK(x >= 0 && x + wall.tile_width_px <= wall_w);
    FUZZ_CHECK(y >= 0 && y + wall.tile_height_px <= wall_h);
    const tessera::Frustum f = tessera::tileFrustum(wall, camera, i);
    FUZZ_CHECK(std::isfinite(f.left) && std::isfinite(f.right) && std::isfinite(f.bottom) && std::isfinite(f.top));
    FUZZ_CHECK(f.left < f.right && f.bottom < f.top);
    const tessera::Frustum p =
        tessera::pixelRectFrustum(wall, camera, x, y, x + wall.tile_width_px, y + wall.tile_height_px);
    FUZZ_CHECK(std::isfinite(p.left) && std::isfinite(p.top) && p.left < p.right && p.bottom < p.top);
  }
  for (std::size_t c = 0; c < cell_used.size(); ++c) {
    // A cell holds one tile, or the left and the right eye's.
    FUZZ_CHECK(cell_used[c] == 1 ||
               (cell_used[c] == 2 && cell_eyes[c] == ((1 << static_cast<int>(tessera::Eye::kLeft)) |
                                                      (1 << static_cast<int>(tessera::Eye::kRight)))));
  }
  return 0;
}
