// The built-in point clouds, for tests and benchmarks: deterministic at any
// size (a point depends only on the seed and its index, so a batch size
// changes nothing) and streamed (a few kilobytes of state, whatever the
// count).
//
//   clustered  an n-body-like snapshot in a 1 km box: 40 nodes joined by
//              filaments to their three nearest neighbours, halos with
//              Plummer profiles whose masses follow a power law over four
//              decades (on the nodes and along the filaments), points on
//              the filaments with a Gaussian cross-section, and a uniform
//              background: a density range of about 10^9. Each point has a
//              radius (half the mean spacing at its density, as an SPH
//              smoothing length) and the scalar log_density (log10 of
//              points per cubic metre).
//   scanned    points sampled on the surfaces of the built-in plant by area
//              (stratified, so exactly the count asked for), with the
//              surface's normals and colours and no radius, as a laser scan
//              of the site would give.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "input/point_source.h"

namespace tessera {

struct PointGeneratorOptions {
  std::uint64_t points = 1'000'000;
  std::uint64_t seed = 1;
};

std::unique_ptr<PointSource> clusteredPointSource(const PointGeneratorOptions& options);
std::unique_ptr<PointSource> scannedPointSource(const PointGeneratorOptions& options);

// "points:clustered:N[:SEED]" or "points:scanned:N[:SEED]" -> a source; null
// when `spec` does not start with "points:". Throws InputError for a bad spec.
std::unique_ptr<PointSource> openPointGenerator(const std::string& spec);

// The side of the clustered set's box; its points lie mostly inside
// [0, side]^3 (halos near a face reach a little past it).
constexpr double kClusteredBoxSide = 1000.0;

}  // namespace tessera
