// The wall at thumbnail scale: every tile's newest thumbnail placed where the
// tile sits on the wall, bezels and tiles without a picture in dark grey, and
// an optional label per tile. The PNGs and the interactive window show the
// same image.
//
// Geometry: with f = wall.tile_width_px / thumb_width_px (wall pixels per
// mosaic pixel), the mosaic is ceil(wall.wallWidthPx()/f) x
// ceil(wall.wallHeightPx()/f) pixels and tile t's cell has its top-left at
// (floor(tileOffsetXPx(t)/f), floor(tileOffsetYPx(t)/f)) and the thumbnail's
// size, clipped to the mosaic. Not thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/image.h"
#include "common/wall.h"

namespace tessera::client {

constexpr std::uint8_t kMosaicGrey = 48;  // bezels and tiles with no thumbnail yet
// A tile marked missing (its server is gone) gets a frame of this colour, and
// its last picture is shown tinted a third of the way towards it.
constexpr std::uint8_t kMosaicMissingRgb[3] = {220, 40, 40};

struct MosaicCell {
  int x = 0, y = 0;  // top-left in mosaic pixels
  int width = 0, height = 0;
};

struct MosaicLayout {
  double scale = 1.0;  // wall pixels per mosaic pixel
  int width = 0, height = 0;
  std::vector<MosaicCell> cells;  // indexed by tile
};

// `thumb_width_px` and `thumb_height_px` >= 1 (the sizes in the tiles' kHello).
MosaicLayout layoutMosaic(const WallConfig& wall, int thumb_width_px, int thumb_height_px);

class Mosaic {
 public:
  explicit Mosaic(MosaicLayout layout);

  const MosaicLayout& layout() const { return layout_; }
  // Keeps `image` as the tile's newest picture, resized (nearest) to the
  // tile's cell when the sizes differ. `tile` in 0..cells-1.
  void setThumbnail(int tile, RgbImage image, std::uint64_t frame, std::uint64_t seq);
  bool hasThumbnail(int tile) const;
  // Frame and seq of the tile's newest thumbnail; 0 when it has none.
  std::uint64_t thumbnailFrame(int tile) const;
  std::uint64_t thumbnailSeq(int tile) const;
  // Marks the tile as missing (its server left the wall) or present again.
  // The picture is kept: a missing tile shows its last thumbnail, marked.
  void setMissing(int tile, bool missing);
  bool missing(int tile) const;

  // The composed mosaic. `labels[t]` (when present) are the parts of tile t's
  // label, drawn at the top-left of its cell over a darkened band and clipped
  // to the cell: parts share a line (two spaces apart) while it fits the
  // cell's width, else each starts a new one, and the band covers at most
  // half the cell (the last line runs on). `labels_drawn` (may be null)
  // becomes false when no font was available. `zoom` >= 1 enlarges the mosaic
  // (nearest) before the labels are drawn, so a window gets crisp text.
  // Missing tiles (setMissing()) are framed in kMosaicMissingRgb, 2 * zoom
  // pixels wide, and their picture is tinted a third of the way to it.
  RgbImage compose(const std::vector<std::vector<std::string>>& labels, bool* labels_drawn = nullptr,
                   int zoom = 1) const;

 private:
  struct TilePicture {
    RgbImage image;
    std::uint64_t frame = 0, seq = 0;
    bool present = false;
    bool missing = false;
  };
  MosaicLayout layout_;
  std::vector<TilePicture> pictures_;
};

}  // namespace tessera::client
