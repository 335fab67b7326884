// Command-line parsing for tessera-client (CLI11). Checks that need more than
// one option (e.g. --far > --near) run after CLI11's own per-option checks.
#include "client/client_options.h"

#include <cmath>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

namespace tessera::client {

namespace {

void addVec3(CLI::App& app, const char* name, std::vector<double>& storage, const std::string& help) {
  app.add_option(name, storage, help + "; three numbers, e.g. 1 2 3 or 1,2,3")
      ->expected(3)
      ->delimiter(',')
      ->type_name("FLOAT");
}

// CLI11's PositiveNumber and NonNegativeNumber print the range up to DBL_MAX;
// these say what is meant.
CLI::Validator numberAbove(double minimum, bool inclusive) {
  const std::string description =
      inclusive ? ">= " + CLI::detail::to_string(minimum) : "> " + CLI::detail::to_string(minimum);
  return CLI::Validator(
      [minimum, inclusive, description](std::string& input) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(input, value) || !std::isfinite(value) ||
            (inclusive ? value < minimum : value <= minimum)) {
          return input + " is out of range; valid: a number " + description;
        }
        return {};
      },
      description, "NUMBER" + description);
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

int badArgument(const std::string& message) {
  std::cerr << "tessera-client: error: " << message << "\nRun with --help for more information.\n";
  return 1;
}

}  // namespace

int parseClientOptions(int argc, const char* const* argv, ClientOptions& options) {
  CLI::App
      app{"tessera-client: streams cameras to the tile servers of a Tessera display wall and "
          "shows their thumbnails as a mosaic of the wall.\n"
          "The client listens; every tessera-server rank connects to it (--client HOST:PORT).\n"
          "Headless (when --path or --orbit is given without --interactive): plays the camera path, "
          "or the orbit generated around the scene, writes stats.csv, mosaic_<frame>.png and "
          "summary.txt to --out, prints the summary, and exits.\n"
          "Interactive (--interactive, or neither --path nor --orbit): a window with the live mosaic, "
          "starting from the path's first keyframe or else from the view that fits the whole scene; "
          "W/A/S/D move, Q/E down/up, Shift faster, left-drag looks, O toggles orbit mode (left-drag "
          "orbits, scroll zooms), R re-fits the view to the whole scene, Esc quits.\n"
          "The client never reads the scene: tile 0 reports its bounds, from which it fits views, the "
          "orbit and the depth range (common/camera_fit.h).",
          "tessera-client"};
  app.footer(
      "Log lines (the listening address and port, tiles connecting and leaving, refused "
      "connections with their reason) go to stderr; the summary to stdout.\n"
      "Exit status: 0 done; 1 bad command line, configuration or environment (no display, "
      "port in use); 2 tiles did not connect within --connect-timeout (headless); 3 the run "
      "failed (tiles stopped answering within --stall-timeout, tiles that left did not come "
      "back within --reconnect-timeout, an output file could not be written); 130 interrupted by SIGINT/SIGTERM "
      "(outputs written, servers told to quit "
      "unless --keep-servers).");

  std::string pace = "lockstep";
  std::vector<double> eye, target, up;
  double fov_deg = 50.0;

  app.add_option("--wall", options.wall_path, "Wall configuration (JSON); required")->required()->type_name("FILE");
  app.add_option("--port", options.port, "TCP port to listen on for the tile servers (0: any free port, printed)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--bind", options.bind_address,
                 "Address to listen on (IPv4 or IPv6); loopback unless given: 0.0.0.0 (or the address of one "
                 "interface) for tile servers on other hosts, with --secret")
      ->type_name("ADDR")
      ->capture_default_str();
  app.add_option("--connect-timeout", options.connect_timeout_s,
                 "Seconds to wait for every tile to connect before playback; headless: exit 2 "
                 "after, naming the missing tiles; interactive: a warning, the window waits")
      ->check(numberAbove(0.0, false))
      ->type_name("SECONDS")
      ->capture_default_str();
  auto* path_option = app.add_option("--path", options.path_file,
                                     "Camera-path file to play (headless unless --interactive); see "
                                     "common/camera_path.h for the format")
                          ->type_name("FILE");
  auto* orbit_option =
      app.add_flag("--orbit", options.orbit,
                   "Headless: play the orbit generated around the scene (a full turn in 24 s about the "
                   "view that fits the bounds tile 0 reports, slightly above; the first camera waits for "
                   "the bounds)")
          ->excludes(path_option);
  app.add_option("--write-path", options.write_path,
                 "Headless: also write the camera path played (the generated orbit, or the --path loaded) "
                 "to FILE, for a benchmark to replay with --path")
      ->type_name("FILE");
  app.add_flag("--interactive", options.interactive,
               "Open the mosaic window and fly the camera (the default without --path or --orbit)")
      ->excludes(orbit_option);
  app.add_option("--rate", options.rate_hz, "Cameras per second of path time")
      ->check(numberAbove(0.0, false))
      ->type_name("HZ")
      ->capture_default_str();
  app.add_option("--frames", options.max_frames,
                 "Play at most N frames (0: the whole path, floor(duration*rate)+1 frames)")
      ->check(numberAbove(0.0, true))
      ->type_name("N")
      ->capture_default_str();
  app.add_option("--near", options.near_m,
                 "Near clipping distance in metres (default: 1e-4 of the scene's bounding radius)")
      ->check(numberAbove(0.0, false))
      ->type_name("METRES");
  app.add_option("--far", options.far_m,
                 "Far clipping distance in metres, > --near (default: 1000 times the scene's bounding "
                 "radius)")
      ->check(numberAbove(0.0, false))
      ->type_name("METRES");
  app.add_option("--pace", pace,
                 "lockstep: send camera k+1 after every tile drew camera k; realtime: send at "
                 "--rate regardless (the wall draws the newest)")
      ->check(CLI::IsMember({"lockstep", "realtime"}))
      ->type_name("MODE")
      ->capture_default_str();
  app.add_option("--capture-frames", options.capture_frames,
                 "Path frames (0-based, comma-separated) whose cameras carry the capture flag "
                 "(servers write their tiles and the wall image)")
      ->delimiter(',')
      ->check(numberAbove(0.0, true))
      ->type_name("K,K,...");
  app.add_flag("--capture-last", options.capture_last,
               "Set the capture flag on the last frame's camera (with --rest-s the servers also write the exact "
               "image they refine it to, wall_seq<seq>_exact.png)");
  app.add_option("--rest-s", options.rest_s,
                 "Headless: after the last camera (or each of --rest-at) the camera rests up to this long while "
                 "the run waits for the wall's exact image (the servers refine a resting camera, tessera-server "
                 "--refine-at-rest); the summary reports the time from that camera to the exact image (0: no rest)")
      ->check(numberAbove(0.0, true))
      ->type_name("SECONDS")
      ->capture_default_str();
  app.add_option("--rest-at", options.rest_at,
                 "Headless, with --rest-s: the path frames (0-based, comma-separated) after which the camera rests, "
                 "then the path goes on (default: the last frame)")
      ->delimiter(',')
      ->check(numberAbove(0.0, true))
      ->type_name("K,K,...");
  app.add_flag("--keep-servers", options.keep_servers,
               "Leave the servers running after the path (default: send them quit)");
  app.add_option("--stall-timeout", options.stall_timeout_s,
                 "Seconds without an answer from a tile before the run fails (exit 3)")
      ->check(numberAbove(0.0, false))
      ->type_name("SECONDS")
      ->capture_default_str();
  app.add_option("--reconnect-timeout", options.reconnect_timeout_s,
                 "Headless: seconds to wait for tiles that left the wall (a server died) to come back "
                 "before the run fails (exit 3); the path pauses (lockstep) or goes on (realtime) "
                 "meanwhile, and --stall-timeout only counts while every tile is connected. "
                 "Interactive: the window waits as long as it takes")
      ->check(numberAbove(0.0, false))
      ->type_name("SECONDS")
      ->capture_default_str();
  app.add_option("--out", options.out_dir, "Output folder (created) for stats.csv, mosaic_<frame>.png and summary.txt")
      ->type_name("DIR")
      ->capture_default_str();
  app.add_option("--mosaic-every", options.mosaic_every,
                 "Write a mosaic PNG every K drawn frames (0: only the final one)")
      ->check(numberAbove(0.0, true))
      ->type_name("K")
      ->capture_default_str();
  app.add_option("--summary-json", options.summary_json, "Also write the end-of-run summary as JSON to FILE")
      ->type_name("FILE");
  addVec3(app, "--eye", eye,
          "Interactive: initial eye position in world metres (default: the path's first "
          "keyframe, else the fitted view's)");
  addVec3(app, "--target", target,
          "Interactive: initial point looked at, world metres (default: the path's first "
          "keyframe, else the centre of the scene's bounds)");
  addVec3(app, "--up", up,
          "Interactive: up direction, also the axis the fly camera turns about (default: the "
          "path's first keyframe, else the fitted view's: the thin axis of a flat scene, else +Y)");
  app.add_option("--fov", fov_deg,
                 "Vertical field of view of the whole wall in degrees, (0,180): the interactive start "
                 "(default: the path's first keyframe, else 50) and the generated orbit's (50)")
      ->type_name("DEGREES");
  app.add_option("--record-path", options.record_path,
                 "Interactive: write the flight to this camera-path file (a keyframe every 0.1 s), to replay "
                 "with --path");
  app.add_flag("--quit-servers-on-exit", options.quit_servers_on_exit,
               "Interactive: send the servers quit when the window closes");
  app.add_option("--secret", options.secret_path,
                 "A key file shared with the tile servers' --secret (readable by its owner only, at least 16 "
                 "bytes): each tile proves it before it joins the wall, and a connection that cannot is refused "
                 "(the reason logged; the wall goes on with the proven tiles)")
      ->type_name("FILE");
  auto* head_path = app.add_option("--head-path", options.head_path,
                                   "A tracked viewer's recorded head (common/head_path.h: time, x y z [qw qx qy qz] in "
                                   "the wall file's frame), sent with each camera at its path time (interactive: "
                                   "seconds since the start); every tile's frustum follows the eye")
                        ->check(CLI::ExistingFile);
  app.add_option("--head-udp", options.head_udp,
                 "Live head poses for a tracked viewer: UDP datagrams \"x y z [qw qx qy qz]\" (the wall file's "
                 "frame, metres) on [HOST:]PORT (host 127.0.0.1 unless given); the latest goes with each camera")
      ->excludes(head_path)
      ->type_name("[HOST:]PORT");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    return badArgument(e.what());
  }

  options.pace = pace == "realtime" ? Pace::kRealtime : Pace::kLockstep;
  if (options.near_m && options.far_m && *options.far_m <= *options.near_m) {
    return badArgument("--far " + number(*options.far_m) + " must be greater than --near " + number(*options.near_m));
  }
  if (!options.write_path.empty() && !options.headless()) {
    return badArgument(
        "--write-path needs a headless run (--path or --orbit, without --interactive); "
        "an interactive flight is written with --record-path");
  }
  if (app.count("--fov") > 0) {
    if (!(fov_deg > 0.0 && fov_deg < 180.0)) {
      return badArgument("--fov " + number(fov_deg) + " is out of range; valid: more than 0 and less than 180 degrees");
    }
    options.fov_deg = fov_deg;
  }
  if (eye.size() == 3) options.eye = glm::dvec3(eye[0], eye[1], eye[2]);
  if (target.size() == 3) options.target = glm::dvec3(target[0], target[1], target[2]);
  if (up.size() == 3) options.up = glm::dvec3(up[0], up[1], up[2]);
  if (options.out_dir.empty()) return badArgument("--out must not be empty");
  return -1;
}

}  // namespace tessera::client
