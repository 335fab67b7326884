// Warp maps from a homography or a grid of source coordinates.
#include "projector/warp.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace tessera {
namespace {

using nlohmann::json;

constexpr int kMaxGridPoints = 1024;  // a side

// The source point of output point (s, t) by the grid, bilinearly.
void gridSource(const WarpGrid& g, double s, double t, double& u, double& v) {
  const double gx = s * (g.columns - 1), gy = t * (g.rows - 1);
  const int i = std::clamp(static_cast<int>(std::floor(gx)), 0, g.columns - 2);
  const int j = std::clamp(static_cast<int>(std::floor(gy)), 0, g.rows - 2);
  const double a = gx - i, b = gy - j;
  const auto at = [&](int ci, int cj, int k) { return g.uv[(static_cast<std::size_t>(cj) * g.columns + ci) * 2 + k]; };
  for (int k = 0; k < 2; ++k) {
    const double top = at(i, j, k) * (1 - a) + at(i + 1, j, k) * a;
    const double bottom = at(i, j + 1, k) * (1 - a) + at(i + 1, j + 1, k) * a;
    (k == 0 ? u : v) = top * (1 - b) + bottom * b;
  }
}

// A source coordinate within a thousandth of a pixel centre is that centre:
// the identity, however it is written, samples every pixel exactly.
double snapped(double c) {
  const double r = std::round(c);
  return std::abs(c - r) < 1e-3 ? r : c;
}

}  // namespace

bool readWarpGrid(const std::string& path, WarpGrid& grid, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open the warp grid";
    return false;
  }
  std::ostringstream text;
  text << in.rdbuf();
  json root;
  try {
    root = json::parse(text.str());
  } catch (const json::exception& e) {
    error = path + ": not valid JSON: " + e.what();
    return false;
  }
  const auto size = [&](const char* key, int& value) {
    auto it = root.is_object() ? root.find(key) : root.end();
    if (it == root.end() || !it->is_number_integer() || it->get<long long>() < 2 ||
        it->get<long long>() > kMaxGridPoints) {
      error = path + ": " + key + ": expected an integer 2.." + std::to_string(kMaxGridPoints);
      return false;
    }
    value = it->get<int>();
    return true;
  };
  if (!size("columns", grid.columns) || !size("rows", grid.rows)) return false;
  const auto uv = root.find("uv");
  const std::size_t points = static_cast<std::size_t>(grid.columns) * grid.rows;
  if (uv == root.end() || !uv->is_array() || uv->size() != points) {
    error = path + ": uv: expected " + std::to_string(points) + " [u, v] pairs (columns x rows)";
    return false;
  }
  grid.uv.resize(points * 2);
  for (std::size_t i = 0; i < points; ++i) {
    const json& p = (*uv)[i];
    for (int k = 0; k < 2; ++k) {
      if (!p.is_array() || p.size() != 2 || !p[k].is_number() || !std::isfinite(p[k].get<double>())) {
        error = path + ": uv[" + std::to_string(i) + "]: expected [u, v], two finite numbers, found " + p.dump();
        return false;
      }
      grid.uv[i * 2 + k] = p[k].get<double>();
    }
  }
  return true;
}

bool makeWarpMap(const WarpConfig& warp, int width, int height, WarpMap& map, std::string& error) {
  map = {};
  map.width = width;
  map.height = height;
  if (warp.kind == WarpConfig::Kind::kNone) return true;
  WarpGrid grid;
  if (warp.kind == WarpConfig::Kind::kGrid && !readWarpGrid(warp.grid_path, grid, error)) return false;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  map.x0.resize(pixels);
  map.y0.resize(pixels);
  map.fx.resize(pixels);
  map.fy.resize(pixels);
  const double* h = warp.homography;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double s = (x + 0.5) / width, t = (y + 0.5) / height;
      double u = 0.0, v = 0.0;
      if (warp.kind == WarpConfig::Kind::kGrid) {
        gridSource(grid, s, t, u, v);
      } else {
        const double w = h[6] * s + h[7] * t + h[8];
        u = (h[0] * s + h[1] * t + h[2]) / w;
        v = (h[3] * s + h[4] * t + h[5]) / w;
        if (!(w > 0.0)) u = v = -1.0;  // behind the projection's horizon
      }
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0)) {
        map.x0[i] = -1;
        map.identity = false;
        continue;
      }
      // The source in pixels, centres at whole numbers, clamped to the edge
      // pixels' centres for the half pixel outside them.
      const double sx = std::clamp(snapped(u * width - 0.5), 0.0, width - 1.0);
      const double sy = std::clamp(snapped(v * height - 0.5), 0.0, height - 1.0);
      const int ix = std::min(static_cast<int>(sx), width - 1), iy = std::min(static_cast<int>(sy), height - 1);
      map.x0[i] = ix;
      map.y0[i] = iy;
      map.fx[i] = static_cast<std::uint16_t>(std::lround((sx - ix) * 256.0));
      map.fy[i] = static_cast<std::uint16_t>(std::lround((sy - iy) * 256.0));
      map.identity = map.identity && ix == x && iy == y && map.fx[i] == 0 && map.fy[i] == 0;
    }
  }
  if (map.identity) map = WarpMap{width, height, true, {}, {}, {}, {}};
  return true;
}

}  // namespace tessera
