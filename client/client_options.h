// tessera-client's command line: every option, its unit and default, parsed
// with CLI11 and checked (ranges, --far > --near, fov in (0,180)).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace tessera::client {

enum class Pace {
  kLockstep,  // camera k+1 only after every tile drew camera k
  kRealtime,  // cameras at the wall-clock rate; the wall draws the newest
};

struct ClientOptions {
  std::string wall_path;                   // --wall (required)
  std::string bind_address = "127.0.0.1";  // loopback unless told: --bind 0.0.0.0 for servers on other hosts
  int port = 7450;                         // 0 picks a free port (printed)
  double connect_timeout_s = 60.0;
  std::string path_file;     // --path; empty: none
  bool orbit = false;        // --orbit: play the generated orbit of the scene
  std::string write_path;    // --write-path: the played path as a file; empty: none
  bool interactive = false;  // also the mode when neither --path nor --orbit is given
  double rate_hz = 30.0;
  int max_frames = 0;  // --frames; 0: the whole path
  // Depth range; unset: from the scene's size (common/camera_fit.h,
  // fitDepthRange() of the bounds tile 0 reports).
  std::optional<double> near_m, far_m;
  Pace pace = Pace::kLockstep;
  std::vector<int> capture_frames;
  bool capture_last = false;
  // Headless: how long the camera rests after the path frames `rest_at`
  // (empty: the last one) while the run waits for the wall's exact image
  // (the servers refine it, see tessera-server --refine-at-rest); 0: it
  // does not rest.
  double rest_s = 0.0;
  std::vector<int> rest_at;
  bool keep_servers = false;
  double stall_timeout_s = 30.0;
  // Headless: how long the run waits for tiles that left the wall to come
  // back (e.g. the servers started again) before it gives up (exit 3).
  double reconnect_timeout_s = 300.0;
  std::string out_dir = "out";
  int mosaic_every = 10;     // 0: no periodic mosaics
  std::string summary_json;  // empty: none
  std::optional<glm::dvec3> eye, target, up;
  std::optional<double> fov_deg;
  bool quit_servers_on_exit = false;
  std::string record_path;  // --record-path: the interactive flight as a path file; empty: none
  std::string head_path;    // --head-path: a recorded head (common/head_path.h); empty: none
  std::string head_udp;     // --head-udp [HOST:]PORT: live head poses; empty: none
  std::string secret_path;  // --secret: a key file the tiles must prove they share; empty: none

  // Headless when a path (or the orbit) is given and --interactive is not.
  bool headless() const { return (!path_file.empty() || orbit) && !interactive; }
};

// Parses and checks `argv`. Returns -1 when the client should run with
// `options` filled in; otherwise the process exit status, the message already
// printed: 0 after --help, 1 for a bad command line (naming the option, what
// was given and what is valid).
int parseClientOptions(int argc, const char* const* argv, ClientOptions& options);

}  // namespace tessera::client
