// Captures of the wall: every rank writes its tile of a frame, and rank 0
// gathers the tiles into the whole wall's image (bezels black).
#pragma once

#include <cstdint>
#include <string>

#include "common/image.h"
#include "common/wall.h"

namespace tessera {

// Writes `tile` (this rank's tile of camera `seq`) as tile<rank>_seq<seq><suffix>.png
// into `dir`, and gathers every tile on rank 0, which writes
// wall_seq<seq><suffix>.png (suffix "_exact": the exact image the wall
// refined to while that camera rested). On a stereo wall that image is the
// left eye's, and wall_seq<seq><suffix>_right.png the right eye's.
// A collective over MPI_COMM_WORLD: every rank calls it
// for the same frames (the frame collective decides them). A file that
// cannot be written is reported on stderr; the wall goes on.
//
// On a wall with final passes (`projected` given on every rank, or on none:
// what each projector shows, projector/final_pass.h), each rank also writes
// tile<rank>_seq<seq><suffix>_projected.png, and rank 0 the wall as its
// projectors light it, wall_seq<seq><suffix>_lit.png: every projected tile
// at its place, summed in light (values to the power `gamma`, added, and
// back), as if every projector were square on to the wall.
void captureWall(const std::string& dir, const WallConfig& wall, int rank, std::uint64_t seq, const RgbImage& tile,
                 const char* suffix = "", const RgbImage* projected = nullptr, double gamma = 2.2);

}  // namespace tessera
