// A display wall as its users describe it, read from config/*.json: the
// physical rectangle, the tiles (a grid with bezels, or projectors each
// lighting an area of its own, overlapping their neighbours), each tile's
// pixels, where it is shown and its final pass (edge blending, warping).
// Also each tile's off-axis sub-frustum of the camera's whole-wall frustum.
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

// How a tile's final pass moves its picture before the projector shows it
// (a projector not square on to its screen, a curved screen). Coordinates
// are fractions of the tile's image, (0,0) its top-left corner, (1,1) its
// bottom-right: each pixel of the projector shows the tile's picture at the
// point its output coordinate maps to (black outside the picture).
struct WarpConfig {
  enum class Kind { kNone, kHomography, kGrid };
  Kind kind = Kind::kNone;
  // Row-major 3x3 matrix: output (s, t, 1) -> source (u w, v w, w).
  double homography[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  // A grid of source coordinates in a file (projector/warp.h reads it),
  // resolved against the wall file's folder.
  std::string grid_path;
};

// Which of the viewer's eyes a tile shows: both (one picture, from between
// them) or one of a stereo pair (passive stereo: two tiles, or projectors,
// over one screen area).
enum class Eye { kMono, kLeft, kRight };

// A tile that shows both eyes itself (a stereo display, an active-stereo
// projector): each frame it draws the left and the right eye, packed side by
// side or one above the other into its picture (each eye at half the width
// or height, the whole tile's view, as stereo displays expect), or into the
// left and right back buffers of a quad-buffered window.
enum class StereoLayout { kNone, kSideBySide, kTopBottom, kQuadBuffer };

// One tile: where it is (a grid wall: its cell, column 0 the left, row 0 the
// top; a projector wall: the area it lights), the MPI rank that draws it,
// its display and its final pass.
struct TileConfig {
  TileConfig() = default;
  // A grid tile.
  TileConfig(int column_, int row_, int rank_, TileDisplay display_ = {})
      : column(column_), row(row_), rank(rank_), display(display_) {}

  int column = 0;  // -1 on a projector wall
  int row = 0;     // -1 on a projector wall
  int rank = 0;
  TileDisplay display;
  // A projector wall's tile: the area it lights, in metres from the wall's
  // bottom-left corner (x along bottom_right_m - bottom_left_m, y along
  // top_left_m - bottom_left_m), and its top-left pixel in the whole wall's
  // image, where parsing rounded the area to (the tile's frustum is that
  // pixel rectangle's, so overlapping tiles draw the same pixels).
  double area_m[4] = {0, 0, 0, 0};  // left, bottom, right, top
  int offset_px[2] = {0, 0};
  // An image (the tile's size) that multiplies the tile's pixels in the final
  // pass, as calibration tools write blend masks; resolved against the wall
  // file's folder. Empty: the blend comes from the wall's areas.
  std::string blend_mask_path;
  WarpConfig warp;
  Eye eye = Eye::kMono;
  StereoLayout stereo_layout = StereoLayout::kNone;  // with eye kMono only
};

// Edge blending where projectors overlap: each projector's share of the
// light falls off towards its edges inside the overlap, so the shares at
// any point add up to one (projector/blend.h computes them from the areas).
struct BlendConfig {
  bool enabled = false;
  double curve = 2.0;       // exponent of the ramp: 1 linear, larger flatter at both ends
  double gamma = 2.2;       // the projectors' response: light = value^gamma
  double black_lift = 0.0;  // one projector's black, a fraction of its white: raised to the overlaps' black
};

// A tile's place on the wall as fractions of the wall's width and height,
// measured from the wall's bottom-left corner: u to the right, v upwards.
struct TileRect {
  double u0 = 0.0, u1 = 1.0, v0 = 0.0, v1 = 1.0;
};

enum class WallLayout { kGrid, kAreas };

struct WallConfig {
  std::string name;
  WallLayout layout = WallLayout::kGrid;
  // Physical corners in metres (any frame; only the rectangle they span
  // matters for the frusta). bottom_right - bottom_left and top_left -
  // bottom_left must be perpendicular.
  glm::dvec3 bottom_left_m{0.0}, bottom_right_m{1.0, 0.0, 0.0}, top_left_m{0.0, 1.0, 0.0};
  int columns = 1;  // a grid wall's; 0 on a projector wall
  int rows = 1;
  int tile_width_px = 1280;
  int tile_height_px = 1024;
  double bezel_x_m = 0.0;         // gap between neighbouring columns (both mullions together)
  double bezel_y_m = 0.0;         // gap between neighbouring rows
  std::vector<TileConfig> tiles;  // indexed by rank: tiles[r].rank == r
  BlendConfig blend;
  double eye_separation_m = 0.064;  // wall.stereo: between the eyes of stereo tiles
  int area_wall_px[2] = {0, 0};     // a projector wall's whole image, in pixels

  double widthM() const;
  double heightM() const;
  int tileCount() const { return static_cast<int>(tiles.size()); }
  // Index into `tiles` of the tile at (column,row), or -1 (always on a
  // projector wall).
  int tileAt(int column, int row) const;
  // "column 1, row 0" or "area 1.20..2.40 x 0.00..0.90 m": a tile in messages.
  std::string tileLabel(int tile) const;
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
// most kMaxWallImagePx a side, ranks a permutation of 0..n-1. A grid wall:
// every (column,row) in range and used by exactly one tile, or by a stereo
// pair (one tile for each eye). A projector wall (tiles with "area_m", no
// grid): every area inside the wall, of the aspect of the tile's pixels, all
// at one pixel density (within 1%), the whole image at most 2^28 pixels, and
// no tile for both eyes over a stereo pair. Stereo layouts need even sizes
// and, when they pack both eyes, no final pass. Paths in the file (blend
// masks, warp grids) are resolved against the folder of `source`.
WallConfig parseWallConfig(const std::string& json_text, const std::string& source);
WallConfig loadWallConfig(const std::string& path);

// The camera's frustum for the whole wall: vertical field of view fov_y_rad,
// aspect = wall width / wall height (bezels included), symmetric; for an
// eye camera (Camera::off_axis), the wall's rectangle seen from its eye.
Frustum wallFrustum(const WallConfig& wall, const Camera& camera);

// A point of the wall file's frame in the wall's own: relative to the
// wall's centre, along its axes (x right, y up, z towards the viewer).
glm::dvec3 wallFromFile(const WallConfig& wall, const glm::dvec3& point_m);

// Where the untracked viewer's eye is in the wall's frame: (0, 0, D), at
// the distance D = height / (2 tan(fov_y / 2)) from which the wall fills the
// camera's field of view. The camera's world pose places this point.
glm::dvec3 nominalEye(const WallConfig& wall, const Camera& camera);

// The closest an eye may be to the wall's plane, as a fraction of the
// wall's height: a head nearer (or behind it) is held there.
constexpr double kMinEyeDistance = 0.01;

// The camera a tile draws with: `viewer` itself for one eye untracked (the
// symmetric frustum, exactly as without tracking); else an off-axis eye
// camera. Its eye is the tracked head's position (`head`, in the wall file's
// frame; the nominal eye without one), moved half the eye separation along
// the head's right axis (the wall's without a head) for Eye::kLeft and
// kRight; its world position is the viewer's plus that eye's offset from the
// nominal eye, along the viewer's axes, one metre for one metre (the world
// is in metres); its orientation the viewer's.
Camera eyeCamera(const WallConfig& wall, const Camera& viewer, const HeadPose* head, Eye eye);

// The off-axis part of wallFrustum() that `tile` covers, bezels excluded.
Frustum tileFrustum(const WallConfig& wall, const Camera& camera, int tile);

// The sub-frustum covering a pixel rectangle of the full wall image
// (x0,y0 top-left inclusive, x1,y1 exclusive), used by the reference renderer.
Frustum pixelRectFrustum(const WallConfig& wall, const Camera& camera, int x0, int y0, int x1, int y1);

}  // namespace tessera
