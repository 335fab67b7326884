// Mosaic layout and composition: tiles placed by their pixel offsets on the
// full wall image divided by the thumbnail scale, so bezels keep their
// proportions. Cost: one blit per tile and a few text renders per compose.
#include "client/mosaic.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "image_io/image_io.h"

namespace tessera::client {

namespace {

int scaledFloor(int wall_px, double scale) {
  // The epsilon keeps exact quotients (e.g. 2560 / 8) from rounding down.
  return static_cast<int>(std::floor(static_cast<double>(wall_px) / scale + 1e-9));
}

int scaledCeil(int wall_px, double scale) {
  return static_cast<int>(std::ceil(static_cast<double>(wall_px) / scale - 1e-9));
}

void darkenRect(RgbImage& image, int x0, int y0, int x1, int y1) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y) {
    std::uint8_t* p = image.row(y) + static_cast<std::size_t>(x0) * 3;
    for (int i = 0; i < (x1 - x0) * 3; ++i) p[i] = static_cast<std::uint8_t>(p[i] / 2);
  }
}

// DejaVu Sans averages a little under 0.6 em per character.
int estimatedTextWidth(const std::string& text, int text_px) {
  return static_cast<int>(std::ceil(0.6 * text_px * static_cast<double>(text.size())));
}

// Joins consecutive label parts, two spaces apart, while a line still fits.
std::vector<std::string> packLabel(const std::vector<std::string>& parts, int width_px, int text_px) {
  std::vector<std::string> lines;
  for (const std::string& part : parts) {
    if (!lines.empty() && estimatedTextWidth(lines.back() + "  " + part, text_px) <= width_px) {
      lines.back() += "  " + part;
    } else {
      lines.push_back(part);
    }
  }
  return lines;
}

// Tints the cell's picture a third of the way to red and draws a red frame.
void markMissing(RgbImage& image, MosaicCell cell, int zoom) {
  const int x0 = std::max(cell.x * zoom, 0), y0 = std::max(cell.y * zoom, 0);
  const int x1 = std::min((cell.x + cell.width) * zoom, image.width);
  const int y1 = std::min((cell.y + cell.height) * zoom, image.height);
  const int border = 2 * zoom;
  for (int y = y0; y < y1; ++y) {
    std::uint8_t* p = image.row(y);
    for (int x = x0; x < x1; ++x) {
      std::uint8_t* px = p + static_cast<std::size_t>(x) * 3;
      const bool edge = x - x0 < border || x1 - 1 - x < border || y - y0 < border || y1 - 1 - y < border;
      for (int c = 0; c < 3; ++c) {
        px[c] = edge ? kMosaicMissingRgb[c] : static_cast<std::uint8_t>((2 * px[c] + kMosaicMissingRgb[c]) / 3);
      }
    }
  }
}

}  // namespace

MosaicLayout layoutMosaic(const WallConfig& wall, int thumb_width_px, int thumb_height_px) {
  assert(thumb_width_px >= 1 && thumb_height_px >= 1);
  MosaicLayout layout;
  layout.scale = static_cast<double>(wall.tile_width_px) / thumb_width_px;
  layout.width = std::max(1, scaledCeil(wall.wallWidthPx(), layout.scale));
  layout.height = std::max(1, scaledCeil(wall.wallHeightPx(), layout.scale));
  layout.cells.resize(static_cast<std::size_t>(wall.tileCount()));
  for (int t = 0; t < wall.tileCount(); ++t) {
    MosaicCell& cell = layout.cells[static_cast<std::size_t>(t)];
    cell.x = std::min(scaledFloor(wall.tileOffsetXPx(t), layout.scale), layout.width);
    cell.y = std::min(scaledFloor(wall.tileOffsetYPx(t), layout.scale), layout.height);
    cell.width = std::min(thumb_width_px, layout.width - cell.x);
    cell.height = std::min(thumb_height_px, layout.height - cell.y);
  }
  return layout;
}

Mosaic::Mosaic(MosaicLayout layout) : layout_(std::move(layout)), pictures_(layout_.cells.size()) {}

void Mosaic::setThumbnail(int tile, RgbImage image, std::uint64_t frame, std::uint64_t seq) {
  assert(tile >= 0 && static_cast<std::size_t>(tile) < pictures_.size());
  const MosaicCell& cell = layout_.cells[static_cast<std::size_t>(tile)];
  TilePicture& picture = pictures_[static_cast<std::size_t>(tile)];
  if (image.width <= 0 || image.height <= 0 || cell.width <= 0 || cell.height <= 0) return;
  if (image.width != cell.width || image.height != cell.height) {
    image = resizeNearest(image, cell.width, cell.height);
  }
  picture.image = std::move(image);
  picture.frame = frame;
  picture.seq = seq;
  picture.present = true;
}

bool Mosaic::hasThumbnail(int tile) const { return pictures_[static_cast<std::size_t>(tile)].present; }

std::uint64_t Mosaic::thumbnailFrame(int tile) const { return pictures_[static_cast<std::size_t>(tile)].frame; }

std::uint64_t Mosaic::thumbnailSeq(int tile) const { return pictures_[static_cast<std::size_t>(tile)].seq; }

void Mosaic::setMissing(int tile, bool missing) {
  assert(tile >= 0 && static_cast<std::size_t>(tile) < pictures_.size());
  pictures_[static_cast<std::size_t>(tile)].missing = missing;
}

bool Mosaic::missing(int tile) const { return pictures_[static_cast<std::size_t>(tile)].missing; }

RgbImage Mosaic::compose(const std::vector<std::vector<std::string>>& labels, bool* labels_drawn, int zoom) const {
  assert(zoom >= 1);
  RgbImage image(layout_.width, layout_.height, kMosaicGrey);
  for (std::size_t t = 0; t < pictures_.size(); ++t) {
    if (pictures_[t].present) {
      blit(pictures_[t].image, image, layout_.cells[t].x, layout_.cells[t].y);
    }
  }
  if (zoom > 1) image = resizeNearest(image, layout_.width * zoom, layout_.height * zoom);
  for (std::size_t t = 0; t < pictures_.size(); ++t) {
    if (pictures_[t].missing) markMissing(image, layout_.cells[t], zoom);
  }
  if (labels_drawn != nullptr) *labels_drawn = true;
  constexpr float kWhite[3] = {1.0f, 1.0f, 1.0f};
  for (std::size_t t = 0; t < labels.size() && t < layout_.cells.size(); ++t) {
    if (labels[t].empty()) continue;
    MosaicCell cell = layout_.cells[t];
    cell.x *= zoom;
    cell.y *= zoom;
    cell.width *= zoom;
    cell.height *= zoom;
    if (cell.width <= 0 || cell.height <= 0) continue;
    const int text_px = std::clamp(cell.height / 9, 9, 22);
    const int line_px = text_px + 2;
    std::vector<std::string> lines = packLabel(labels[t], cell.width - 6, text_px);
    // At most half the cell is label: in small cells the rest of the parts
    // run on in the last line (and are clipped) so the picture stays visible.
    const std::size_t max_lines = static_cast<std::size_t>(std::max(1, cell.height / 2 / line_px));
    while (lines.size() > max_lines) {
      lines[lines.size() - 2] += "  " + lines.back();
      lines.pop_back();
    }
    int band_width = 0;
    for (const std::string& line : lines) {
      band_width = std::max(band_width, estimatedTextWidth(line, text_px) + 6);
    }
    // Drawn on a copy of the cell and copied back: labels never spill over
    // the bezels or the neighbouring tiles.
    RgbImage cell_image(cell.width, cell.height);
    for (int y = 0; y < cell.height; ++y) {
      const std::uint8_t* src = image.row(cell.y + y) + static_cast<std::size_t>(cell.x) * 3;
      std::copy(src, src + static_cast<std::size_t>(cell.width) * 3, cell_image.row(y));
    }
    darkenRect(cell_image, 0, 0, band_width, 2 + line_px * static_cast<int>(lines.size()));
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const int y = 2 + line_px * static_cast<int>(i);
      if (!drawText(cell_image, 3, y, lines[i], text_px, kWhite) && labels_drawn != nullptr) {
        *labels_drawn = false;
      }
    }
    blit(cell_image, image, cell.x, cell.y);
  }
  return image;
}

}  // namespace tessera::client
