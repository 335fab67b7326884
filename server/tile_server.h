// One rank's tile server: from the client's cameras to the tile's swap.
// Each rank draws its tile of the camera the ranks agreed on through its
// TileScene (tile_scene.h), culling with its own off-axis sub-frustum, and
// meets the others in one polled collective before it swaps (seeds/000
// ch. 5.3).
//
// Frame loop, per rank:
//   collective  = swap barrier of frame N and agreement on the camera of N+1
//   share       the agreed camera, broadcast by a rank that holds it when
//               some rank does not (its client link dropped that camera)
//   present N   (swap), send N's statistics (with its barrier wait)
//   draw N+1    if the agreed camera is new: draw, finish, read back for a
//               thumbnail or a capture; if the camera rests on every rank
//               and some tile is not settled: draw it again, finer (a rest
//               frame, seeds/002 sec. 4)
//
// Thread: runTileServer() runs on the thread that called MPI_Init, which
// becomes the thread of the tile's context; the client link and the scene
// run their own threads inside it.
#pragma once

#include <cstdint>
#include <string>

#include "server/tile_scene.h"

namespace tessera {

struct TileServerOptions {
  std::string wall_path;    // wall configuration (JSON)
  std::string client_host;  // tessera-client's address
  std::uint16_t client_port = 0;
  int thumb_factor = 0;  // 0: autoThumbFactor() of the wall
  double max_fps = 0.0;  // 0: no cap
  // > 0: hold the wall at this frame rate (a cap too, unless max_fps is set)
  // by each moving frame's LOD threshold (frame_rate_target.h); a scene in
  // memory is only capped.
  double target_fps = 0.0;
  std::string capture_dir;         // empty: no captures; else an existing folder
  std::string secret_path;         // --secret: a key file shared with the client; empty: none
  std::string display = "config";  // config (as the wall file says), headless, window
  // Testing aid: rank `stall_rank` sleeps `stall_ms` after drawing each of
  // the frames stall_first .. stall_first + stall_count - 1 (frame numbers of
  // this server run, from 0), as a slow tile would.
  double stall_ms = 0.0;
  std::uint64_t stall_first = 0, stall_count = 0;
  int stall_rank = 0;
  double peer_timeout_s = 0.0;  // 0: wait for the other ranks for ever
  // Threads of a CPU renderer (--renderer embree) per rank; 0: the host's
  // cores shared among the ranks on it, at least 1 each.
  int render_threads = 0;
  // While the camera rests, draw it again with the exact image's settings
  // until every tile is settled (TileScene::settled()).
  bool refine_at_rest = true;
  // What the tile draws: a scene in memory, or a dataset directory
  // (tessera-build) out of core; and --quiet.
  TileSceneOptions scene;
};

// Runs this rank's tile of the wall in MPI_COMM_WORLD (`size` ranks, one a
// tile) until a client or the tile's window asks to quit. Returns the exit
// status: 0, or 1 when the options do not fit the wall or a tile failed to start
// (every rank returns 1 alike, after saying why). Exits the process
// (status 3) when the other ranks stop meeting it within peer_timeout_s.
// Throws ConfigError for a bad wall file (every rank alike).
int runTileServer(const TileServerOptions& options, int rank, int size);

}  // namespace tessera
