// Colour maps for scalar data: the same table on every tile, the mosaic and
// the reference renderer, chosen by name in the scene's configuration.
// Each map is 17 evenly spaced control colours (those of matplotlib's maps
// of the same names), linearly interpolated in sRGB bytes.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace tessera {

struct ColorMap {
  std::string name;
  std::array<Rgba8, 17> stops{};
  // The colour at t in [0, 1] (clamped; NaN maps to 0).
  Rgba8 at(double t) const;
  // `n` colours sampled at (i + 0.5) / n: a texture of the map.
  std::vector<Rgba8> table(int n) const;
};

// viridis (the default), inferno, coolwarm or grey; false for another name.
bool colorMapByName(const std::string& name, ColorMap& out);
// "viridis, inferno, coolwarm, grey": for messages.
const char* colorMapNames();

}  // namespace tessera
