// Wall configuration parsing/validation and the off-axis tile sub-frusta.
// The whole wall (bezels included) spans the camera's symmetric frustum; a
// tile's frustum is the part of its near-plane window it covers (iWalk's
// skewed sub-frustum, seeds/000 ch. 5.1). Everything in double precision.
#include "common/wall.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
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

// A grid wall's bezels leave room for the tiles, and its whole image stays
// small enough for int pixel arithmetic everywhere (bezels far wider than the
// tiles would overflow it).
void checkGridBezels(const WallConfig& cfg, const std::string& source) {
  if (cfg.bezel_x_m * (cfg.columns - 1) >= cfg.widthM()) {
    refuse(source, "wall.bezel_m[0]",
           "bezels leave no room for the tiles; the wall is " + std::to_string(cfg.widthM()) + " m wide");
  }
  if (cfg.bezel_y_m * (cfg.rows - 1) >= cfg.heightM()) {
    refuse(source, "wall.bezel_m[1]",
           "bezels leave no room for the tiles; the wall is " + std::to_string(cfg.heightM()) + " m high");
  }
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

std::string WallConfig::tileLabel(int tile) const {
  const TileConfig& t = tiles.at(tile);
  char text[128];
  if (layout == WallLayout::kAreas) {
    std::snprintf(text, sizeof text, "area %.2f..%.2f x %.2f..%.2f m", t.area_m[0], t.area_m[2], t.area_m[1],
                  t.area_m[3]);
  } else {
    std::snprintf(text, sizeof text, "column %d, row %d", t.column, t.row);
  }
  return text;
}

TileRect WallConfig::tileRect(int tile) const {
  const TileConfig& t = tiles.at(tile);
  if (layout == WallLayout::kAreas) {
    // The pixel rectangle parsing rounded the area to, in the arithmetic of
    // pixelRectFrustum(): a tile draws exactly those pixels of the whole wall.
    const double w = area_wall_px[0], h = area_wall_px[1];
    return {t.offset_px[0] / w, (t.offset_px[0] + tile_width_px) / w, 1.0 - (t.offset_px[1] + tile_height_px) / h,
            1.0 - t.offset_px[1] / h};
  }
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
  if (layout == WallLayout::kAreas) return area_wall_px[0];
  const double tile_w = (widthM() - bezel_x_m * (columns - 1)) / columns;
  return columns * tile_width_px + (columns - 1) * bezelPx(bezel_x_m, tile_w, tile_width_px);
}

int WallConfig::wallHeightPx() const {
  if (layout == WallLayout::kAreas) return area_wall_px[1];
  const double tile_h = (heightM() - bezel_y_m * (rows - 1)) / rows;
  return rows * tile_height_px + (rows - 1) * bezelPx(bezel_y_m, tile_h, tile_height_px);
}

int WallConfig::tileOffsetXPx(int tile) const {
  if (layout == WallLayout::kAreas) return tiles.at(tile).offset_px[0];
  const double tile_w = (widthM() - bezel_x_m * (columns - 1)) / columns;
  return tiles.at(tile).column * (tile_width_px + bezelPx(bezel_x_m, tile_w, tile_width_px));
}

int WallConfig::tileOffsetYPx(int tile) const {
  if (layout == WallLayout::kAreas) return tiles.at(tile).offset_px[1];
  const double tile_h = (heightM() - bezel_y_m * (rows - 1)) / rows;
  return tiles.at(tile).row * (tile_height_px + bezelPx(bezel_y_m, tile_h, tile_height_px));
}

namespace {

// The wall's "blend" object.
BlendConfig parseBlend(const json& b, const std::string& source) {
  if (!b.is_object()) refuse(source, "wall.blend", "expected an object (curve, gamma, black_lift), found " + b.dump());
  refuseUnknownKeys(b, "wall.blend", source, {"curve", "gamma", "black_lift"});
  BlendConfig blend;
  blend.enabled = true;
  const auto within = [&](const char* key, double lo, double hi, double& value) {
    auto it = b.find(key);
    if (it == b.end()) return;
    const std::string field = std::string("wall.blend.") + key;
    value = number(*it, field, source);
    if (!(value >= lo && value <= hi)) {
      refuse(source, field, it->dump() + " is out of range; valid " + json(lo).dump() + ".." + json(hi).dump());
    }
  };
  within("curve", 0.25, 16.0, blend.curve);
  within("gamma", 1.0, 4.0, blend.gamma);
  within("black_lift", 0.0, 0.25, blend.black_lift);
  return blend;
}

std::string resolvedPath(const json& v, const std::string& field, const std::string& source) {
  if (!v.is_string() || v.get<std::string>().empty()) refuse(source, field, "expected a file name, found " + v.dump());
  const std::filesystem::path p(v.get<std::string>());
  if (p.is_absolute()) return p.string();
  return (std::filesystem::path(source).parent_path() / p).string();
}

// A tile's "warp" object: {"homography": [9 numbers]} or {"grid": "file"}.
WarpConfig parseWarp(const json& w, const std::string& field, const std::string& source) {
  if (!w.is_object() || w.size() != 1) {
    refuse(source, field, "expected {\"homography\": [9 numbers]} or {\"grid\": \"file\"}, found " + w.dump());
  }
  refuseUnknownKeys(w, field, source, {"homography", "grid"});
  WarpConfig warp;
  if (auto g = w.find("grid"); g != w.end()) {
    warp.kind = WarpConfig::Kind::kGrid;
    warp.grid_path = resolvedPath(*g, field + ".grid", source);
    return warp;
  }
  const json& h = w["homography"];
  if (!h.is_array() || h.size() != 9) {
    refuse(source, field + ".homography", "expected 9 numbers (a row-major 3x3 matrix), found " + h.dump());
  }
  warp.kind = WarpConfig::Kind::kHomography;
  for (int i = 0; i < 9; ++i) {
    warp.homography[i] = number(h[i], field + ".homography[" + std::to_string(i) + "]", source);
  }
  const double* m = warp.homography;
  const double det =
      m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (!(std::abs(det) > 1e-12)) refuse(source, field + ".homography", "is singular (determinant 0)");
  return warp;
}

// A projector wall's areas: each inside the wall and of its pixels' aspect,
// all at one pixel density, rounded to the whole wall's pixel grid.
void placeAreas(WallConfig& cfg, const std::string& source) {
  const double w = cfg.widthM(), h = cfg.heightM();
  const int tw = cfg.tile_width_px, th = cfg.tile_height_px;
  double density_sum = 0.0;
  for (const TileConfig& t : cfg.tiles) {
    density_sum += tw / (t.area_m[2] - t.area_m[0]) + th / (t.area_m[3] - t.area_m[1]);
  }
  const double density = density_sum / (2.0 * cfg.tileCount());  // pixels per metre
  for (int i = 0; i < cfg.tileCount(); ++i) {
    const TileConfig& t = cfg.tiles[i];
    const std::string field = "tiles[" + std::to_string(i) + "].area_m";
    const double dx = tw / (t.area_m[2] - t.area_m[0]), dy = th / (t.area_m[3] - t.area_m[1]);
    if (std::abs(dx / dy - 1.0) > 0.01) {
      refuse(source, field,
             "is " + std::to_string(t.area_m[2] - t.area_m[0]) + " m x " + std::to_string(t.area_m[3] - t.area_m[1]) +
                 " m but its pixels are " + std::to_string(tw) + "x" + std::to_string(th) +
                 "; the area and tile_pixels must have the same aspect within 1%");
    }
    if (std::abs(dx / density - 1.0) > 0.01) {
      refuse(source, field,
             "has " + std::to_string(dx) + " pixels a metre where the wall's tiles have " + std::to_string(density) +
                 " on average; every tile of one wall must have the same pixel density within 1%");
    }
  }
  if (!(w * density <= kMaxWallImagePx) || !(h * density <= kMaxWallImagePx)) {
    refuse(source, "tiles",
           "the whole wall would be more than " + std::to_string(kMaxWallImagePx) +
               " pixels a side at the tiles' pixel density");
  }
  cfg.area_wall_px[0] = std::max(tw, static_cast<int>(std::lround(w * density)));
  cfg.area_wall_px[1] = std::max(th, static_cast<int>(std::lround(h * density)));
  // The whole wall's image is gathered in memory by a capture.
  constexpr double kMaxWallImagePixels = 1 << 28;
  if (static_cast<double>(cfg.area_wall_px[0]) * cfg.area_wall_px[1] > kMaxWallImagePixels) {
    refuse(source, "tiles",
           "the whole wall would be " + std::to_string(cfg.area_wall_px[0]) + "x" +
               std::to_string(cfg.area_wall_px[1]) + " pixels at the tiles' pixel density, more than 2^28");
  }
  // A tile for both eyes over a stereo pair's screen would light both eyes
  // there twice: stereo pairs and tiles for both eyes must not overlap.
  for (int i = 0; i < cfg.tileCount(); ++i) {
    for (int j = 0; j < cfg.tileCount(); ++j) {
      const TileConfig &a = cfg.tiles[i], &b = cfg.tiles[j];
      if (a.eye != Eye::kMono || b.eye == Eye::kMono) continue;
      if (a.area_m[0] < b.area_m[2] && b.area_m[0] < a.area_m[2] && a.area_m[1] < b.area_m[3] &&
          b.area_m[1] < a.area_m[3]) {
        refuse(source, "tiles[" + std::to_string(i) + "].area_m",
               "overlaps tiles[" + std::to_string(j) +
                   "], one eye of a stereo pair; a tile for both eyes must not light a stereo screen");
      }
    }
  }
  for (TileConfig& t : cfg.tiles) {
    const long x = std::lround(t.area_m[0] * density), y = std::lround((h - t.area_m[3]) * density);
    t.offset_px[0] = static_cast<int>(std::clamp<long>(x, 0, cfg.area_wall_px[0] - tw));
    t.offset_px[1] = static_cast<int>(std::clamp<long>(y, 0, cfg.area_wall_px[1] - th));
  }
}

}  // namespace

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
  auto tiles_it = root.find("tiles");
  // A projector wall: its tiles say where they are ("area_m"), it has no grid.
  const bool by_area = tiles_it != root.end() && tiles_it->is_array() && !tiles_it->empty() &&
                       (*tiles_it)[0].is_object() && (*tiles_it)[0].contains("area_m");
  if (by_area) {
    cfg.layout = WallLayout::kAreas;
    cfg.columns = cfg.rows = 0;
    for (const char* grid_key : {"columns", "rows", "bezel_m"}) {
      if (wall.contains(grid_key)) {
        refuse(source, std::string("wall.") + grid_key,
               "a wall whose tiles give their area_m has no grid; remove it (or give the tiles column and row "
               "instead of area_m)");
      }
    }
    refuseUnknownKeys(wall, "wall", source,
                      {"bottom_left_m", "bottom_right_m", "top_left_m", "tile_pixels", "blend", "stereo"});
  } else {
    refuseUnknownKeys(wall, "wall", source,
                      {"bottom_left_m", "bottom_right_m", "top_left_m", "columns", "rows", "tile_pixels", "bezel_m",
                       "blend", "stereo"});
  }
  cfg.bottom_left_m =
      point3(need(wall, "bottom_left_m", "wall", source, "[x, y, z] in metres"), "wall.bottom_left_m", source);
  cfg.bottom_right_m =
      point3(need(wall, "bottom_right_m", "wall", source, "[x, y, z] in metres"), "wall.bottom_right_m", source);
  cfg.top_left_m = point3(need(wall, "top_left_m", "wall", source, "[x, y, z] in metres"), "wall.top_left_m", source);
  if (!by_area) {
    cfg.columns = positiveInt(need(wall, "columns", "wall", source, "an integer >= 1"), "wall.columns", source, 64);
    cfg.rows = positiveInt(need(wall, "rows", "wall", source, "an integer >= 1"), "wall.rows", source, 64);
  }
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
      refuse(source, "wall.bezel_m",
             "must be >= 0 (a negative bezel makes neighbouring tiles overlap; overlapping projectors give each "
             "tile its area_m instead of a grid)");
    }
  }
  if (auto b = wall.find("blend"); b != wall.end()) cfg.blend = parseBlend(*b, source);
  if (auto s = wall.find("stereo"); s != wall.end()) {
    if (!s->is_object()) refuse(source, "wall.stereo", "expected an object (eye_separation_m), found " + s->dump());
    refuseUnknownKeys(*s, "wall.stereo", source, {"eye_separation_m"});
    if (auto e = s->find("eye_separation_m"); e != s->end()) {
      cfg.eye_separation_m = number(*e, "wall.stereo.eye_separation_m", source);
      if (!(cfg.eye_separation_m >= 0.0 && cfg.eye_separation_m <= 1.0)) {
        refuse(source, "wall.stereo.eye_separation_m", e->dump() + " is out of range; valid 0..1 (metres)");
      }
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
  if (!by_area) checkGridBezels(cfg, source);

  if (tiles_it == root.end()) {
    // All tiles headless, rank = row-major index.
    for (int r = 0; r < cfg.rows; ++r) {
      for (int c = 0; c < cfg.columns; ++c) cfg.tiles.emplace_back(c, r, r * cfg.columns + c);
    }
    checkSquarePixels(cfg, source);
    return cfg;
  }
  if (!tiles_it->is_array()) refuse(source, "tiles", "expected an array of tile objects");
  constexpr int kMaxAreaTiles = 4096;
  const int cells = cfg.columns * cfg.rows;
  if (by_area && tiles_it->size() > kMaxAreaTiles) {
    refuse(source, "tiles", "lists more than " + std::to_string(kMaxAreaTiles) + " tiles");
  }
  // A grid cell holds one tile, or a stereo pair (a tile for each eye).
  if (!by_area &&
      (tiles_it->size() < static_cast<std::size_t>(cells) || tiles_it->size() > 2 * static_cast<std::size_t>(cells))) {
    refuse(source, "tiles",
           "lists " + std::to_string(tiles_it->size()) + " tiles; the " + std::to_string(cfg.columns) + "x" +
               std::to_string(cfg.rows) + " grid needs exactly " + std::to_string(cells) +
               " (or up to twice as many, for stereo pairs of \"eye\": \"left\" and \"right\")");
  }
  const int n = static_cast<int>(tiles_it->size());
  std::vector<TileConfig> by_rank(n);
  std::vector<int> cell_owner(by_area ? 0 : cells, -1), rank_owner(n, -1);
  std::vector<int> cell_eyes(cell_owner.size(), 0);
  std::vector<bool> cell_paired(cell_owner.size(), false);
  for (int i = 0; i < n; ++i) {
    const json& t = (*tiles_it)[i];
    const std::string field = "tiles[" + std::to_string(i) + "]";
    if (!t.is_object()) {
      refuse(source, field, by_area ? "expected an object with area_m" : "expected an object with column, row");
    }
    if (!by_area && t.contains("area_m")) {
      refuse(source, field + ".area_m",
             "tiles[0] has none: either every tile gives its area_m (a projector wall, no grid) or none does");
    }
    if (by_area) {
      refuseUnknownKeys(t, field, source,
                        {"area_m", "rank", "display", "monitor", "position_px", "fullscreen", "blend_mask", "warp",
                         "eye", "stereo_layout"});
    } else {
      refuseUnknownKeys(t, field, source,
                        {"column", "row", "rank", "display", "monitor", "position_px", "fullscreen", "blend_mask",
                         "warp", "eye", "stereo_layout"});
    }
    TileConfig tc;
    auto cell = [&](const char* key, int limit) {
      const json& v = need(t, key, field, source, "an integer");
      if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() >= limit) {
        refuse(source, field + "." + key, v.dump() + " is out of range; valid 0.." + std::to_string(limit - 1));
      }
      return v.get<int>();
    };
    if (by_area) {
      tc.column = tc.row = -1;
      const json& a = need(t, "area_m", field, source, "[left, bottom, right, top] in metres");
      if (!a.is_array() || a.size() != 4) {
        refuse(source, field + ".area_m",
               "expected [left, bottom, right, top] in metres from the wall's bottom-left corner, found " + a.dump());
      }
      for (int k = 0; k < 4; ++k) tc.area_m[k] = number(a[k], field + ".area_m[" + std::to_string(k) + "]", source);
      // Half a pixel of slack: areas measured to the millimetre may reach
      // that far past the wall's edge (they are rounded to its pixels).
      const double slack = 0.5 * std::abs(tc.area_m[2] - tc.area_m[0]) / cfg.tile_width_px;
      if (!(tc.area_m[0] < tc.area_m[2]) || !(tc.area_m[1] < tc.area_m[3]) || tc.area_m[0] < -slack ||
          tc.area_m[1] < -slack || tc.area_m[2] > cfg.widthM() + slack || tc.area_m[3] > cfg.heightM() + slack) {
        refuse(source, field + ".area_m",
               a.dump() + " is not a rectangle inside the wall; valid left < right within 0.." +
                   std::to_string(cfg.widthM()) + " m, bottom < top within 0.." + std::to_string(cfg.heightM()) + " m");
      }
    } else {
      tc.column = cell("column", cfg.columns);
      tc.row = cell("row", cfg.rows);
    }
    tc.rank = i;
    if (t.contains("rank")) tc.rank = cell("rank", n);
    tc.display = parseDisplay(t, field, source);
    if (auto m = t.find("blend_mask"); m != t.end())
      tc.blend_mask_path = resolvedPath(*m, field + ".blend_mask", source);
    if (auto w = t.find("warp"); w != t.end()) tc.warp = parseWarp(*w, field + ".warp", source);
    if (auto e = t.find("eye"); e != t.end()) {
      if (!e->is_string() || (*e != "left" && *e != "right" && *e != "both")) {
        refuse(source, field + ".eye", e->dump() + " is not an eye; valid: \"left\", \"right\", \"both\"");
      }
      tc.eye = *e == "left" ? Eye::kLeft : *e == "right" ? Eye::kRight : Eye::kMono;
    }
    if (auto l = t.find("stereo_layout"); l != t.end()) {
      if (!l->is_string() || (*l != "side_by_side" && *l != "top_bottom" && *l != "quad_buffer")) {
        refuse(source, field + ".stereo_layout",
               l->dump() + " is not a stereo layout; valid: \"side_by_side\", \"top_bottom\", \"quad_buffer\"");
      }
      tc.stereo_layout = *l == "side_by_side" ? StereoLayout::kSideBySide
                         : *l == "top_bottom" ? StereoLayout::kTopBottom
                                              : StereoLayout::kQuadBuffer;
      if (tc.eye != Eye::kMono) {
        refuse(source, field + ".stereo_layout", "a tile with a stereo layout shows both eyes; drop its \"eye\"");
      }
      const bool packed = tc.stereo_layout != StereoLayout::kQuadBuffer;
      if (packed && (!tc.blend_mask_path.empty() || tc.warp.kind != WarpConfig::Kind::kNone || cfg.blend.enabled)) {
        refuse(source, field + ".stereo_layout",
               "a tile that packs both eyes into its picture has no final pass (blend, blend_mask, warp); "
               "quad_buffer has one for each eye");
      }
      // quad_buffer too: without quad buffers it packs the eyes side by side.
      if ((tc.stereo_layout != StereoLayout::kTopBottom && cfg.tile_width_px % 2 != 0) ||
          (tc.stereo_layout == StereoLayout::kTopBottom && cfg.tile_height_px % 2 != 0)) {
        refuse(source, field + ".stereo_layout",
               std::string("halves the tile's ") + (tc.stereo_layout != StereoLayout::kTopBottom ? "width" : "height") +
                   ": tile_pixels must be even there");
      }
    }
    if (!by_area) {
      // A cell holds one tile, or a stereo pair: one tile for each eye.
      const int c = tc.row * cfg.columns + tc.column;
      if (cell_owner[c] >= 0 && tc.eye != Eye::kMono && cell_eyes[c] != static_cast<int>(tc.eye) &&
          cell_eyes[c] != static_cast<int>(Eye::kMono) && !cell_paired[c]) {
        cell_paired[c] = true;
      } else if (cell_owner[c] >= 0) {
        refuse(source, field,
               "overlaps tiles[" + std::to_string(cell_owner[c]) + "]: both are column " + std::to_string(tc.column) +
                   ", row " + std::to_string(tc.row));
      }
      if (cell_owner[c] < 0) {
        cell_owner[c] = i;
        cell_eyes[c] = static_cast<int>(tc.eye);
      }
    }
    if (rank_owner[tc.rank] >= 0) {
      refuse(source, field + ".rank",
             std::to_string(tc.rank) + " is already used by tiles[" + std::to_string(rank_owner[tc.rank]) +
                 "]; ranks must be 0.." + std::to_string(n - 1) + ", each once");
    }
    rank_owner[tc.rank] = i;
    by_rank[tc.rank] = tc;
  }
  for (int c = 0; c < static_cast<int>(cell_owner.size()); ++c) {
    const std::string where = "column " + std::to_string(c % cfg.columns) + ", row " + std::to_string(c / cfg.columns);
    if (cell_owner[c] < 0) refuse(source, "tiles", "no tile is at " + where + "; every cell of the grid needs one");
    if (cell_eyes[c] != static_cast<int>(Eye::kMono) && !cell_paired[c]) {
      refuse(source, "tiles[" + std::to_string(cell_owner[c]) + "].eye",
             "is the only tile at " + where + "; a stereo tile needs one of the other eye in its cell");
    }
  }
  if (by_area) {  // checked in the file's order, so that messages name the entries as written
    std::vector<TileConfig> in_file_order(n);
    for (const TileConfig& tc : by_rank) in_file_order[rank_owner[tc.rank]] = tc;
    cfg.tiles = std::move(in_file_order);
    placeAreas(cfg, source);
    for (const TileConfig& tc : cfg.tiles) by_rank[tc.rank] = tc;
  }
  cfg.tiles = std::move(by_rank);
  if (!by_area) checkSquarePixels(cfg, source);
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
  if (camera.off_axis) {
    // The wall's rectangle, centred on the origin of its frame, seen from the
    // eye and scaled onto the near plane (seen from an eye, a tile's part of
    // it stays the same fraction, so tileFrustum() holds as it is).
    const glm::dvec3& e = camera.eye_wall_m;
    const double k = camera.near_m / e.z, w = wall.widthM(), h = wall.heightM();
    f.left = (-0.5 * w - e.x) * k;
    f.right = (0.5 * w - e.x) * k;
    f.bottom = (-0.5 * h - e.y) * k;
    f.top = (0.5 * h - e.y) * k;
    return f;
  }
  f.top = camera.near_m * std::tan(camera.fov_y_rad * 0.5);
  f.bottom = -f.top;
  f.right = f.top * wall.widthM() / wall.heightM();
  f.left = -f.right;
  return f;
}

namespace {

// The wall's axes in the wall file's frame: right, up, and towards the viewer.
void wallAxes(const WallConfig& wall, glm::dvec3& x, glm::dvec3& y, glm::dvec3& z) {
  x = glm::normalize(wall.bottom_right_m - wall.bottom_left_m);
  y = glm::normalize(wall.top_left_m - wall.bottom_left_m);
  z = glm::cross(x, y);
}

}  // namespace

glm::dvec3 wallFromFile(const WallConfig& wall, const glm::dvec3& point_m) {
  glm::dvec3 x, y, z;
  wallAxes(wall, x, y, z);
  const glm::dvec3 centre = wall.bottom_left_m + 0.5 * (wall.bottom_right_m - wall.bottom_left_m) +
                            0.5 * (wall.top_left_m - wall.bottom_left_m);
  const glm::dvec3 d = point_m - centre;
  return {glm::dot(d, x), glm::dot(d, y), glm::dot(d, z)};
}

glm::dvec3 nominalEye(const WallConfig& wall, const Camera& camera) {
  return {0.0, 0.0, 0.5 * wall.heightM() / std::tan(0.5 * camera.fov_y_rad)};
}

Camera eyeCamera(const WallConfig& wall, const Camera& viewer, const HeadPose* head, Eye eye) {
  if (!head && eye == Eye::kMono) return viewer;
  const glm::dvec3 nominal = nominalEye(wall, viewer);
  glm::dvec3 e = head ? wallFromFile(wall, head->position) : nominal;
  if (eye != Eye::kMono) {
    glm::dvec3 right{1.0, 0.0, 0.0};
    if (head) {
      glm::dvec3 x, y, z;
      wallAxes(wall, x, y, z);
      const glm::dvec3 r = head->orientation * glm::dvec3(1.0, 0.0, 0.0);
      right = {glm::dot(r, x), glm::dot(r, y), glm::dot(r, z)};
    }
    e += (eye == Eye::kLeft ? -0.5 : 0.5) * wall.eye_separation_m * right;
  }
  e.z = std::max(e.z, kMinEyeDistance * wall.heightM());
  Camera c = viewer;
  c.off_axis = true;
  c.eye_wall_m = e;
  c.position = viewer.position + viewer.orientation * (e - nominal);
  return c;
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
