// The final pass: blend tables, warp and mask, applied per frame.
#include "projector/final_pass.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "image_io/image_io.h"
#include "projector/blend.h"

namespace tessera {
namespace {

constexpr int kShareSteps = 4096;

// The 256 output values of one (share, covering) pair.
void appendTable(std::vector<std::uint8_t>& tables, double share, double lift, double gamma) {
  for (int c = 0; c < 256; ++c) {
    const double light = std::min(1.0, share * std::pow(c / 255.0, gamma) + lift);
    tables.push_back(static_cast<std::uint8_t>(std::lround(255.0 * std::pow(light, 1.0 / gamma))));
  }
}

}  // namespace

bool wallHasFinalPasses(const WallConfig& wall) {
  if (wall.blend.enabled) return true;
  for (const TileConfig& t : wall.tiles) {
    if (!t.blend_mask_path.empty() || t.warp.kind != WarpConfig::Kind::kNone) return true;
  }
  return false;
}

bool FinalPass::init(const WallConfig& wall, int tile, std::string& error) {
  width_ = wall.tile_width_px;
  height_ = wall.tile_height_px;
  const TileConfig& config = wall.tiles.at(tile);
  std::vector<std::string> parts;
  if (!config.blend_mask_path.empty()) {
    if (!readImage(config.blend_mask_path, mask_, error)) {
      error = "blend mask: " + error;
      return false;
    }
    if (mask_.width != width_ || mask_.height != height_) {
      error = config.blend_mask_path + ": the blend mask is " + std::to_string(mask_.width) + "x" +
              std::to_string(mask_.height) + " pixels; the tile is " + std::to_string(width_) + "x" +
              std::to_string(height_);
      return false;
    }
    parts.push_back("blend mask " + config.blend_mask_path);
  } else if (wall.blend.enabled) {
    const BlendMap blend = blendMap(wall, tile);
    const double gamma = wall.blend.gamma, black = wall.blend.black_lift;
    appendTable(tables_, 1.0, 0.0, gamma);                  // table 0: the identity
    std::map<std::pair<int, int>, std::uint16_t> table_of;  // (share in 4096ths, covering)
    table_of[{kShareSteps, blend.most_covering}] = 0;
    lut_of_pixel_.resize(blend.share.size());
    std::size_t blended = 0;
    for (std::size_t i = 0; i < blend.share.size(); ++i) {
      const int step = static_cast<int>(std::lround(blend.share[i] * kShareSteps));
      const int covering = std::min<int>(blend.covering[i], blend.most_covering);
      if (table_of.size() >= 65535) {
        error = "the blend needs more than 65535 tables (shares times overlapping tiles); too many tiles overlap";
        return false;
      }
      const auto [it, added] = table_of.try_emplace({step, covering}, static_cast<std::uint16_t>(table_of.size()));
      if (added) {
        const double share = static_cast<double>(step) / kShareSteps;
        appendTable(tables_, share, share * (blend.most_covering - covering) * black, gamma);
      }
      lut_of_pixel_[i] = it->second;
      blended += it->second != 0;
    }
    if (blended == 0) {
      lut_of_pixel_.clear();
      tables_.clear();
    } else {
      char line[160];
      std::snprintf(line, sizeof line, "blend over %.1f%% of the pixels (curve %g, gamma %g, black lift %g)",
                    100.0 * blended / blend.share.size(), wall.blend.curve, gamma, black);
      parts.push_back(line);
    }
  }
  if (!makeWarpMap(config.warp, width_, height_, warp_, error)) return false;
  if (!warp_.identity) {
    parts.push_back(config.warp.kind == WarpConfig::Kind::kGrid ? "warp by " + config.warp.grid_path
                                                                : std::string("warp by a homography"));
  }
  for (const std::string& p : parts) description_ += (description_.empty() ? "" : ", ") + p;
  return true;
}

RgbImage FinalPass::apply(const RgbImage& picture) const {
  RgbImage out = picture;
  if (!lut_of_pixel_.empty()) {
    std::uint8_t* p = out.pixels.data();
    for (std::size_t i = 0; i < lut_of_pixel_.size(); ++i, p += 3) {
      const std::uint8_t* table = tables_.data() + static_cast<std::size_t>(lut_of_pixel_[i]) * 256;
      p[0] = table[p[0]];
      p[1] = table[p[1]];
      p[2] = table[p[2]];
    }
  }
  if (!warp_.identity) {
    const RgbImage source = std::move(out);
    out = RgbImage(width_, height_, 0);
    for (std::size_t i = 0; i < warp_.x0.size(); ++i) {
      if (warp_.x0[i] < 0) continue;
      const int x = warp_.x0[i], y = warp_.y0[i];
      const int x1 = std::min(x + 1, width_ - 1), y1 = std::min(y + 1, height_ - 1);
      const std::uint32_t fx = warp_.fx[i], fy = warp_.fy[i];
      const std::uint8_t* a = source.row(y) + 3 * x;
      const std::uint8_t* b = source.row(y) + 3 * x1;
      const std::uint8_t* c = source.row(y1) + 3 * x;
      const std::uint8_t* d = source.row(y1) + 3 * x1;
      std::uint8_t* o = out.pixels.data() + 3 * i;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t top = a[k] * (256 - fx) + b[k] * fx, bottom = c[k] * (256 - fx) + d[k] * fx;
        o[k] = static_cast<std::uint8_t>((top * (256 - fy) + bottom * fy + 32768) >> 16);
      }
    }
  }
  if (mask_.width > 0) {
    for (std::size_t i = 0; i < out.pixels.size(); ++i) {
      out.pixels[i] = static_cast<std::uint8_t>((out.pixels[i] * mask_.pixels[i] + 127) / 255);
    }
  }
  return out;
}

}  // namespace tessera
