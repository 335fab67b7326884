// The colour maps (color_map.h).
#include "common/color_map.h"

#include <algorithm>
#include <cmath>

namespace tessera {
namespace {

struct Named {
  const char* name;
  std::array<Rgba8, 17> stops;
};

constexpr Rgba8 c(int r, int g, int b) {
  return {static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g), static_cast<std::uint8_t>(b), 255};
}

const Named kMaps[] = {
    {"viridis",
     {c(68, 1, 84), c(72, 24, 106), c(71, 45, 123), c(66, 64, 134), c(59, 82, 139), c(51, 99, 141), c(44, 114, 142),
      c(38, 130, 142), c(33, 145, 140), c(31, 160, 136), c(40, 174, 128), c(63, 188, 115), c(94, 201, 98),
      c(132, 212, 75), c(173, 220, 48), c(216, 226, 25), c(253, 231, 37)}},
    {"inferno",
     {c(0, 0, 4), c(11, 7, 36), c(33, 12, 74), c(61, 9, 101), c(87, 16, 110), c(113, 25, 110), c(138, 34, 106),
      c(163, 44, 97), c(188, 55, 84), c(210, 70, 68), c(228, 90, 49), c(241, 115, 29), c(249, 142, 9), c(252, 172, 17),
      c(249, 203, 53), c(242, 234, 105), c(252, 255, 164)}},
    {"coolwarm",
     {c(59, 76, 192), c(78, 104, 216), c(98, 130, 234), c(119, 154, 247), c(141, 176, 254), c(163, 194, 254),
      c(185, 208, 249), c(204, 217, 237), c(221, 220, 220), c(236, 211, 197), c(245, 196, 172), c(247, 176, 147),
      c(244, 152, 122), c(235, 125, 98), c(221, 95, 75), c(202, 59, 55), c(180, 4, 38)}},
    {"grey",
     {c(0, 0, 0), c(16, 16, 16), c(32, 32, 32), c(48, 48, 48), c(64, 64, 64), c(80, 80, 80), c(96, 96, 96),
      c(112, 112, 112), c(128, 128, 128), c(143, 143, 143), c(159, 159, 159), c(175, 175, 175), c(191, 191, 191),
      c(207, 207, 207), c(223, 223, 223), c(239, 239, 239), c(255, 255, 255)}},
};

}  // namespace

Rgba8 ColorMap::at(double t) const {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  const double x = t * 16.0;
  const int i = std::min(static_cast<int>(x), 15);
  const double f = x - i;
  const Rgba8 a = stops[i], b = stops[i + 1];
  auto mix = [f](std::uint8_t p, std::uint8_t q) {
    return static_cast<std::uint8_t>(std::lround(p + (static_cast<double>(q) - p) * f));
  };
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b), 255};
}

std::vector<Rgba8> ColorMap::table(int n) const {
  std::vector<Rgba8> out(static_cast<std::size_t>(std::max(n, 1)));
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = at((static_cast<double>(i) + 0.5) / static_cast<double>(out.size()));
  return out;
}

bool colorMapByName(const std::string& name, ColorMap& out) {
  for (const Named& m : kMaps) {
    if (name == m.name) {
      out.name = m.name;
      out.stops = m.stops;
      return true;
    }
  }
  return false;
}

const char* colorMapNames() { return "viridis, inferno, coolwarm, grey"; }

}  // namespace tessera
