// Wall configuration parsing/validation and the off-axis tile sub-frusta.
// The whole wall (bezels included) spans the camera's symmetric frustum; a
// tile's frustum is the part of its near-plane window it covers (iWalk's
// skewed sub-frustum, seeds/000 ch. 5.1). Everything in double precision.
#include "common/wall.h"

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

namespace tessera {
namespace {

using nlohmann::json;

[[noreturn]] void refuse(const std::string& source, const std::string& field, const std::string& why) {
  throw ConfigError(source + ": " + field + ": " + why);
}

const json& need(const json& obj, const char* key, const std::string& path, const std::string& source,
                 const char* expected) {
  if (!obj.is_object()) refuse(source, path, std::string("expected an object"));
  auto it = obj.find(key);
  if (it == obj.end()) {
    refuse(source, path.empty() ? key : path + "." + key, std::string("missing; expected ") + expected);
  }
  return *it;
}

double number(const json& v, const std::string& field, const std::string& source) {
  if (!v.is_number()) refuse(source, field, "expected a number, found " + v.dump());
  const double d = v.get<double>();
  if (!std::isfinite(d)) refuse(source, field, "must be finite");
  return d;
}

int positiveInt(const json& v, const std::string& field, const std::string& source, int max_value) {
  if (!v.is_number_integer()) refuse(source, field, "expected an integer, found " + v.dump());
  const long long i = v.get<long long>();
  if (i < 1 || i > max_value) {
    refuse(source, field, std::to_string(i) + " is out of range; valid 1.." + std::to_string(max_value));
  }
  return static_cast<int>(i);
}

glm::dvec3 point3(const json& v, const std::string& field, const std::string& source) {
  if (!v.is_array() || v.size() != 3) {
    refuse(source, field, "expected [x, y, z] in metres, found " + v.dump());
  }
  return {number(v[0], field + "[0]", source), number(v[1], field + "[1]", source),
          number(v[2], field + "[2]", source)};
}

// Refuses keys a reader would silently ignore (a typo such as "bezels_m"
// would otherwise quietly mean "no bezel").
void refuseUnknownKeys(const json& obj, const std::string& field, const std::string& source,
                       std::initializer_list<const char*> valid) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool known = false;
    for (const char* k : valid) known = known || it.key() == k;
    if (!known) {
      std::string list;
      for (const char* k : valid) list += (list.empty() ? "" : ", ") + std::string(k);
      refuse(source, field.empty() ? it.key() : field + "." + it.key(), "unknown field; valid: " + list);
    }
  }
}

TileDisplay parseDisplay(const json& tile, const std::string& field, const std::string& source) {
  TileDisplay d;
  if (auto it = tile.find("display"); it != tile.end()) {
    if (!it->is_string() || (*it != "headless" && *it != "window")) {
      refuse(source, field + ".display", it->dump() + " is not a display; valid: \"headless\", \"window\"");
    }
    d.mode = *it == "window" ? DisplayMode::kWindow : DisplayMode::kHeadless;
  }
  // The window fields count even for a headless tile: `tessera-server
  // --display window` opens windows where they say.
  if (auto m = tile.find("monitor"); m != tile.end()) {
    if (!m->is_number_integer() || m->get<int>() < 0) {
      refuse(source, field + ".monitor", "expected a monitor index >= 0, found " + m->dump());
    }
    d.monitor = m->get<int>();
  }
  if (auto p = tile.find("position_px"); p != tile.end()) {
    if (!p->is_array() || p->size() != 2 || !(*p)[0].is_number_integer() || !(*p)[1].is_number_integer()) {
      refuse(source, field + ".position_px", "expected [x, y] in desktop pixels, found " + p->dump());
    }
    d.position_px[0] = (*p)[0].get<int>();
    d.position_px[1] = (*p)[1].get<int>();
  }
  if (auto f = tile.find("fullscreen"); f != tile.end()) {
    if (!f->is_boolean()) refuse(source, field + ".fullscreen", "expected true or false, found " + f->dump());
    d.fullscreen = f->get<bool>();
  }
  return d;
}

// Square pixels: a tile's picture has the aspect of its pixels, else every
// image would come out stretched.
void checkSquarePixels(const WallConfig& cfg, const std::string& source) {
  const double tile_w_m = (cfg.widthM() - cfg.bezel_x_m * (cfg.columns - 1)) / cfg.columns;
  const double tile_h_m = (cfg.heightM() - cfg.bezel_y_m * (cfg.rows - 1)) / cfg.rows;
  const double aspect_m = tile_w_m / tile_h_m;
  const double aspect_px = static_cast<double>(cfg.tile_width_px) / cfg.tile_height_px;
  if (std::abs(aspect_m / aspect_px - 1.0) > 0.01) {
    refuse(source, "wall",
           "each tile is " + std::to_string(tile_w_m) + " m x " + std::to_string(tile_h_m) + " m (aspect " +
               std::to_string(aspect_m) + ") but " + std::to_string(cfg.tile_width_px) + "x" +
               std::to_string(cfg.tile_height_px) + " pixels (aspect " + std::to_string(aspect_px) +
               "); corners, bezels and tile_pixels must agree within 1%");
  }
}

}  // namespace

double WallConfig::widthM() const { return glm::length(bottom_right_m - bottom_left_m); }
double WallConfig::heightM() const { return glm::length(top_left_m - bottom_left_m); }

int WallConfig::tileAt(int column, int row) const {
  for (int i = 0; i < tileCount(); ++i) {
    if (tiles[i].column == column && tiles[i].row == row) return i;
  }
  return -1;
}

TileRect WallConfig::tileRect(int tile) const {
  const TileConfig& t = tiles.at(tile);
  const double w = widthM(), h = heightM();
  const double tile_w = (w - bezel_x_m * (columns - 1)) / columns;
  const double tile_h = (h - bezel_y_m * (rows - 1)) / rows;
  TileRect r;
  r.u0 = t.column * (tile_w + bezel_x_m) / w;
  r.u1 = (t.column * (tile_w + bezel_x_m) + tile_w) / w;
  // Row 0 is the top row; v grows upwards from the bottom edge.
  const int from_bottom = rows - 1 - t.row;
  r.v0 = from_bottom * (tile_h + bezel_y_m) / h;
  r.v1 = (from_bottom * (tile_h + bezel_y_m) + tile_h) / h;
  return r;
}

namespace {
// Bezel widths in pixels at the tiles' pixel density.
int bezelPx(double bezel_m, double tile_m, int tile_px) {
  return static_cast<int>(std::lround(bezel_m * tile_px / tile_m));
}
}  // namespace

int WallConfig::wallWidthPx() const {
  const double tile_w = (widthM() - bezel_x_m * (columns - 1)) / columns;
  return columns * tile_width_px + (columns - 1) * bezelPx(bezel_x_m, tile_w, tile_width_px);
}

int WallConfig::wallHeightPx() const {
  const double tile_h = (heightM() - bezel_y_m * (rows - 1)) / rows;
  return rows * tile_height_px + (rows - 1) * bezelPx(bezel_y_m, tile_h, tile_height_px);
}

int WallConfig::tileOffsetXPx(int tile) const {
  const double tile_w = (widthM() - bezel_x_m * (columns - 1)) / columns;
  return tiles.at(tile).column * (tile_width_px + bezelPx(bezel_x_m, tile_w, tile_width_px));
}

int WallConfig::tileOffsetYPx(int tile) const {
  const double tile_h = (heightM() - bezel_y_m * (rows - 1)) / rows;
  return tiles.at(tile).row * (tile_height_px + bezelPx(bezel_y_m, tile_h, tile_height_px));
}

WallConfig parseWallConfig(const std::string& json_text, const std::string& source) {
  json root;
  try {
    // Refuse deep nesting while parsing: values are printed in messages, and
    // printing recurses once per level.
    constexpr int kMaxDepth = 32;
    root = json::parse(json_text, [&source](int depth, json::parse_event_t, json&) {
      if (depth > kMaxDepth) {
        throw ConfigError(source + ": JSON nested deeper than " + std::to_string(kMaxDepth) + " levels");
      }
      return true;
    });
  } catch (const json::parse_error& e) {
    throw ConfigError(source + ": not valid JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  } catch (const json::exception& e) {  // e.g. a number beyond the double range
    throw ConfigError(source + ": not valid JSON: " + e.what());
  }
  if (!root.is_object()) refuse(source, "(top level)", "expected an object with \"wall\" and \"tiles\"");
  refuseUnknownKeys(root, "", source, {"name", "wall", "tiles"});

  WallConfig cfg;
  if (auto n = root.find("name"); n != root.end() && n->is_string()) cfg.name = *n;
  const json& wall = need(root, "wall", "", source, "an object describing the wall");
  if (!wall.is_object()) refuse(source, "wall", "expected an object describing the wall");
  refuseUnknownKeys(wall, "wall", source,
                    {"bottom_left_m", "bottom_right_m", "top_left_m", "columns", "rows", "tile_pixels", "bezel_m"});
  cfg.bottom_left_m =
      point3(need(wall, "bottom_left_m", "wall", source, "[x, y, z] in metres"), "wall.bottom_left_m", source);
  cfg.bottom_right_m =
      point3(need(wall, "bottom_right_m", "wall", source, "[x, y, z] in metres"), "wall.bottom_right_m", source);
  cfg.top_left_m = point3(need(wall, "top_left_m", "wall", source, "[x, y, z] in metres"), "wall.top_left_m", source);
  cfg.columns = positiveInt(need(wall, "columns", "wall", source, "an integer >= 1"), "wall.columns", source, 64);
  cfg.rows = positiveInt(need(wall, "rows", "wall", source, "an integer >= 1"), "wall.rows", source, 64);
  const json& px = need(wall, "tile_pixels", "wall", source, "[width, height] in pixels");
  if (!px.is_array() || px.size() != 2) {
    refuse(source, "wall.tile_pixels", "expected [width, height] in pixels, found " + px.dump());
  }
  cfg.tile_width_px = positiveInt(px[0], "wall.tile_pixels[0]", source, 16384);
  cfg.tile_height_px = positiveInt(px[1], "wall.tile_pixels[1]", source, 16384);
  if (auto b = wall.find("bezel_m"); b != wall.end()) {
    if (!b->is_array() || b->size() != 2) {
      refuse(source, "wall.bezel_m", "expected [between columns, between rows] in metres, found " + b->dump());
    }
    cfg.bezel_x_m = number((*b)[0], "wall.bezel_m[0]", source);
    cfg.bezel_y_m = number((*b)[1], "wall.bezel_m[1]", source);
    if (cfg.bezel_x_m < 0 || cfg.bezel_y_m < 0) {
      refuse(source, "wall.bezel_m", "must be >= 0 (a negative bezel makes neighbouring tiles overlap)");
    }
  }

  const glm::dvec3 right = cfg.bottom_right_m - cfg.bottom_left_m;
  const glm::dvec3 up = cfg.top_left_m - cfg.bottom_left_m;
  if (!(glm::length(right) > 0) || !(glm::length(up) > 0) || !std::isfinite(glm::length(right)) ||
      !std::isfinite(glm::length(up))) {
    refuse(source, "wall", "corners must span a rectangle of finite, non-zero width and height");
  }
  if (std::abs(glm::dot(glm::normalize(right), glm::normalize(up))) > 1e-6) {
    refuse(source, "wall", "bottom_right_m - bottom_left_m must be perpendicular to top_left_m - bottom_left_m");
  }
  if (cfg.bezel_x_m * (cfg.columns - 1) >= cfg.widthM()) {
    refuse(source, "wall.bezel_m[0]",
           "bezels leave no room for the tiles; the wall is " + std::to_string(cfg.widthM()) + " m wide");
  }
  if (cfg.bezel_y_m * (cfg.rows - 1) >= cfg.heightM()) {
    refuse(source, "wall.bezel_m[1]",
           "bezels leave no room for the tiles; the wall is " + std::to_string(cfg.heightM()) + " m high");
  }

  // The full wall image (wallWidthPx/wallHeightPx) must stay small enough for
  // int pixel arithmetic everywhere: bezels far wider than the tiles would
  // overflow it.
  const auto wallPx = [](int count, int tile_px, double span_m, double bezel_m) {
    const double tile_m = (span_m - bezel_m * (count - 1)) / count;
    return static_cast<double>(count) * tile_px + (count - 1) * std::round(bezel_m * tile_px / tile_m);
  };
  if (!(wallPx(cfg.columns, cfg.tile_width_px, cfg.widthM(), cfg.bezel_x_m) <= kMaxWallImagePx)) {
    refuse(source, "wall.bezel_m[0]",
           "the whole wall would be wider than " + std::to_string(kMaxWallImagePx) +
               " pixels at the tiles' pixel density");
  }
  if (!(wallPx(cfg.rows, cfg.tile_height_px, cfg.heightM(), cfg.bezel_y_m) <= kMaxWallImagePx)) {
    refuse(source, "wall.bezel_m[1]",
           "the whole wall would be higher than " + std::to_string(kMaxWallImagePx) +
               " pixels at the tiles' pixel density");
  }

  const int n = cfg.columns * cfg.rows;
  auto tiles_it = root.find("tiles");
  if (tiles_it == root.end()) {
    // All tiles headless, rank = row-major index.
    for (int r = 0; r < cfg.rows; ++r) {
      for (int c = 0; c < cfg.columns; ++c) cfg.tiles.push_back({c, r, r * cfg.columns + c, {}});
    }
    checkSquarePixels(cfg, source);
    return cfg;
  }
  if (!tiles_it->is_array()) refuse(source, "tiles", "expected an array of tile objects");
  if (static_cast<int>(tiles_it->size()) != n) {
    refuse(source, "tiles",
           "lists " + std::to_string(tiles_it->size()) + " tiles; the " + std::to_string(cfg.columns) + "x" +
               std::to_string(cfg.rows) + " grid needs exactly " + std::to_string(n));
  }
  std::vector<TileConfig> by_rank(n);
  std::vector<int> cell_owner(n, -1), rank_owner(n, -1);
  for (int i = 0; i < n; ++i) {
    const json& t = (*tiles_it)[i];
    const std::string field = "tiles[" + std::to_string(i) + "]";
    if (!t.is_object()) refuse(source, field, "expected an object with column, row");
    refuseUnknownKeys(t, field, source, {"column", "row", "rank", "display", "monitor", "position_px", "fullscreen"});
    TileConfig tc;
    auto cell = [&](const char* key, int limit) {
      const json& v = need(t, key, field, source, "an integer");
      if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() >= limit) {
        refuse(source, field + "." + key, v.dump() + " is out of range; valid 0.." + std::to_string(limit - 1));
      }
      return v.get<int>();
    };
    tc.column = cell("column", cfg.columns);
    tc.row = cell("row", cfg.rows);
    tc.rank = i;
    if (t.contains("rank")) tc.rank = cell("rank", n);
    tc.display = parseDisplay(t, field, source);
    const int c = tc.row * cfg.columns + tc.column;
    if (cell_owner[c] >= 0) {
      refuse(source, field,
             "overlaps tiles[" + std::to_string(cell_owner[c]) + "]: both are column " + std::to_string(tc.column) +
                 ", row " + std::to_string(tc.row));
    }
    if (rank_owner[tc.rank] >= 0) {
      refuse(source, field + ".rank",
             std::to_string(tc.rank) + " is already used by tiles[" + std::to_string(rank_owner[tc.rank]) +
                 "]; ranks must be 0.." + std::to_string(n - 1) + ", each once");
    }
    cell_owner[c] = i;
    rank_owner[tc.rank] = i;
    by_rank[tc.rank] = tc;
  }
  cfg.tiles = std::move(by_rank);
  checkSquarePixels(cfg, source);
  return cfg;
}

WallConfig loadWallConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open wall configuration");
  std::ostringstream text;
  text << in.rdbuf();
  return parseWallConfig(text.str(), path);
}

Frustum wallFrustum(const WallConfig& wall, const Camera& camera) {
  Frustum f;
  f.near_m = camera.near_m;
  f.far_m = camera.far_m;
  f.top = camera.near_m * std::tan(camera.fov_y_rad * 0.5);
  f.bottom = -f.top;
  f.right = f.top * wall.widthM() / wall.heightM();
  f.left = -f.right;
  return f;
}

namespace {
Frustum subFrustum(const Frustum& whole, double u0, double u1, double v0, double v1) {
  Frustum f = whole;
  const double w = whole.right - whole.left, h = whole.top - whole.bottom;
  f.left = whole.left + w * u0;
  f.right = whole.left + w * u1;
  f.bottom = whole.bottom + h * v0;
  f.top = whole.bottom + h * v1;
  return f;
}
}  // namespace

Frustum tileFrustum(const WallConfig& wall, const Camera& camera, int tile) {
  const TileRect r = wall.tileRect(tile);
  return subFrustum(wallFrustum(wall, camera), r.u0, r.u1, r.v0, r.v1);
}

Frustum pixelRectFrustum(const WallConfig& wall, const Camera& camera, int x0, int y0, int x1, int y1) {
  const double w = wall.wallWidthPx(), h = wall.wallHeightPx();
  return subFrustum(wallFrustum(wall, camera), x0 / w, x1 / w, 1.0 - y1 / h, 1.0 - y0 / h);
}

}  // namespace tessera
