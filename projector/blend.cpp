// Blend shares from the tiles' pixel rectangles in the whole wall's image.
#include "projector/blend.h"

#include <algorithm>
#include <cmath>

namespace tessera {
namespace {

// A tile's pixels in the whole wall's image: [x0, x1) x [y0, y1), y down.
struct PixelRect {
  int x0, y0, x1, y1;
  bool covers(double x, double y) const { return x > x0 && x < x1 && y > y0 && y < y1; }
};

PixelRect rectOf(const WallConfig& wall, int t) {
  const int x = wall.tileOffsetXPx(t), y = wall.tileOffsetYPx(t);
  return {x, y, x + wall.tile_width_px, y + wall.tile_height_px};
}

// How deep other tiles reach across each edge of `r` (left, right, top,
// bottom): the widest overlap over that edge, 0 where none crosses it.
struct EdgeDepths {
  int left = 0, right = 0, top = 0, bottom = 0;
};

EdgeDepths edgeDepths(const std::vector<PixelRect>& rects, int t) {
  const PixelRect& r = rects[t];
  EdgeDepths d;
  for (int s = 0; s < static_cast<int>(rects.size()); ++s) {
    if (s == t) continue;
    const PixelRect& o = rects[s];
    const bool rows_meet = o.y0 < r.y1 && r.y0 < o.y1;
    const bool columns_meet = o.x0 < r.x1 && r.x0 < o.x1;
    if (rows_meet && o.x0 < r.x0 && r.x0 < o.x1) d.left = std::max(d.left, std::min(o.x1, r.x1) - r.x0);
    if (rows_meet && o.x0 < r.x1 && r.x1 < o.x1) d.right = std::max(d.right, r.x1 - std::max(o.x0, r.x0));
    if (columns_meet && o.y0 < r.y0 && r.y0 < o.y1) d.top = std::max(d.top, std::min(o.y1, r.y1) - r.y0);
    if (columns_meet && o.y0 < r.y1 && r.y1 < o.y1) d.bottom = std::max(d.bottom, r.y1 - std::max(o.y0, r.y0));
  }
  return d;
}

// r(p) of the header for the tile of rectangle `r`, at whole-wall point (x, y).
double weight(const PixelRect& r, const EdgeDepths& d, double curve, double x, double y) {
  double w = 1.0;
  const auto fall = [&](int depth, double distance) {
    if (depth > 0) w *= std::pow(std::min(1.0, distance / depth), curve);
  };
  fall(d.left, x - r.x0);
  fall(d.right, r.x1 - x);
  fall(d.top, y - r.y0);
  fall(d.bottom, r.y1 - y);
  return w;
}

// The rectangles of the tiles that show `eye`: tiles of the other eye of a
// stereo pair light the same screen for the other eye, and never blend with
// these. With `index`, each rectangle's tile.
std::vector<PixelRect> eyeRects(const WallConfig& wall, Eye eye, std::vector<int>* index = nullptr) {
  std::vector<PixelRect> rects;
  for (int t = 0; t < wall.tileCount(); ++t) {
    if (wall.tiles[t].eye != eye) continue;
    rects.push_back(rectOf(wall, t));
    if (index) index->push_back(t);
  }
  return rects;
}

}  // namespace

int mostCoveringTiles(const WallConfig& wall, Eye eye) {
  const std::vector<PixelRect> rects = eyeRects(wall, eye);
  // The deepest point of an arrangement of rectangles lies just inside some
  // rectangle's left edge and some rectangle's top edge.
  std::vector<int> xs, ys;
  for (const PixelRect& r : rects) {
    xs.push_back(r.x0);
    ys.push_back(r.y0);
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  int most = 1;
  std::vector<const PixelRect*> column;
  for (const int x : xs) {
    column.clear();
    for (const PixelRect& r : rects) {
      if (r.covers(x + 0.5, r.y0 + 0.5)) column.push_back(&r);
    }
    for (const int y : ys) {
      int n = 0;
      for (const PixelRect* r : column) n += r->covers(x + 0.5, y + 0.5);
      most = std::max(most, n);
    }
  }
  return most;
}

BlendMap blendMap(const WallConfig& wall, int tile) {
  const Eye eye = wall.tiles.at(tile).eye;
  std::vector<int> tile_of;
  const std::vector<PixelRect> rects = eyeRects(wall, eye, &tile_of);
  const int own_index = static_cast<int>(std::find(tile_of.begin(), tile_of.end(), tile) - tile_of.begin());
  const PixelRect& own = rects[own_index];
  // The tiles over some pixel of this one, this one first (indices into rects).
  std::vector<int> near{own_index};
  for (int s = 0; s < static_cast<int>(rects.size()); ++s) {
    const PixelRect& o = rects[s];
    if (s != own_index && o.x0 < own.x1 && own.x0 < o.x1 && o.y0 < own.y1 && own.y0 < o.y1) near.push_back(s);
  }
  std::vector<EdgeDepths> depths;
  for (const int s : near) depths.push_back(edgeDepths(rects, s));

  BlendMap map;
  map.width = wall.tile_width_px;
  map.height = wall.tile_height_px;
  const std::size_t pixels = static_cast<std::size_t>(map.width) * map.height;
  map.share.assign(pixels, 1.0f);
  map.covering.assign(pixels, 1);
  map.most_covering = wall.blend.black_lift > 0.0 ? mostCoveringTiles(wall, eye) : 1;
  if (near.size() == 1) return map;
  const double curve = wall.blend.curve;
  for (int y = 0; y < map.height; ++y) {
    const double wy = own.y0 + y + 0.5;
    for (int x = 0; x < map.width; ++x) {
      const double wx = own.x0 + x + 0.5;
      const double mine = weight(own, depths[0], curve, wx, wy);
      double sum = mine;
      int covering = 1;
      for (std::size_t k = 1; k < near.size(); ++k) {
        const PixelRect& o = rects[near[k]];
        if (!o.covers(wx, wy)) continue;
        sum += weight(o, depths[k], curve, wx, wy);
        ++covering;
      }
      const std::size_t i = static_cast<std::size_t>(y) * map.width + x;
      map.share[i] = static_cast<float>(mine / sum);
      map.covering[i] = static_cast<std::uint8_t>(std::min(covering, 255));
    }
  }
  return map;
}

}  // namespace tessera
