// How much the tile servers shrink their thumbnails: the mosaic the client
// shows (a window of about kMosaicViewWidthPx x kMosaicViewHeightPx with the
// wall's aspect, and PNGs of at least 960 px wide) is made of them, so they
// should carry about as many pixels as it shows, and no more than it needs.
#pragma once

#include "common/wall.h"

namespace tessera {

// The interactive mosaic window's size: about 1280 px wide or 800 px high,
// the wall's aspect (its image in pixels, bezels included) kept.
constexpr int kMosaicViewWidthPx = 1280;
constexpr int kMosaicViewHeightPx = 800;
void mosaicViewSize(const WallConfig& wall, int& width_px, int& height_px);

// The largest thumbnail factor (tile pixels per thumbnail pixel, 1..64) whose
// mosaic, wallWidthPx() / f x wallHeightPx() / f, still covers the mosaic
// view's size (mosaicViewSize()) in both directions: shown at 1:1 or
// shrunk, never enlarged, unless even full-size thumbnails are smaller
// (f = 1). A 2x2 wall of 1280x1024 tiles gets 2 (thumbnails of 640x512), a
// 2x2 of 320x256 tiles 1, a 4x4 of 1920x1080 tiles 6.
constexpr int kMaxThumbFactor = 64;
int autoThumbFactor(const WallConfig& wall);

}  // namespace tessera
