// tessera-server: one MPI rank per wall tile. Each rank draws its tile of the
// camera the ranks agreed on, culling with its own off-axis sub-frustum, and
// meets the others in one polled collective before it swaps (seeds/000 ch. 5).
//
// Frame loop, per rank:
//   collective  = swap barrier of frame N and agreement on the camera of N+1
//   share       the agreed camera, broadcast by a rank that holds it when
//               some rank does not (its client link dropped that camera)
//   present N   (swap), send N's statistics (with its barrier wait)
//   draw N+1    if the agreed camera is new: cull, draw, finish, read back
#include <mpi.h>

#include <malloc.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "common/camera_fit.h"
#include "common/clock.h"
#include "image_io/image_io.h"
#include "common/thumbnail_factor.h"
#include "common/wall.h"
#include "input/mesh_reader.h"
#include "input/scene_source.h"
#include "server/client_link.h"
#include "server/frame_sync.h"
#include "server/tile_scene.h"
#include "render/platform.h"

namespace {

using namespace tessera;
using Clock = std::chrono::steady_clock;

// CPU time of the whole process (every thread: fetches, the GL driver's), ms.
double processCpuMs() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct Options {
  std::string wall_path;
  std::string client = "127.0.0.1:7450";
  std::string client_host;         // parsed from `client`
  std::uint16_t client_port = 0;
  int thumb_factor = 0;  // 0: autoThumbFactor() of the wall
  double max_fps = 0.0;
  std::string capture_dir;
  std::string display = "config";
  // Testing aid: rank `stall_rank` sleeps `stall_ms` after drawing each of
  // the frames stall_first .. stall_first + stall_count - 1 (frame numbers of
  // this server run, from 0), as a slow tile would.
  double stall_ms = 0.0;
  std::uint64_t stall_first = 0, stall_count = 0;
  int stall_rank = 0;
  double peer_timeout_s = 0.0;  // 0: wait for the other ranks for ever
  // What the tile draws: a scene in memory, or a dataset directory
  // (tessera-build) out of core; and --quiet.
  TileSceneOptions scene;
};

// Writes this rank's tile and gathers the whole wall on rank 0, which writes
// it with bezels black. Every rank calls it for the same frames: the decision
// comes out of the frame collective (SyncResult::capture_seq).
void capture(const Options& opt, const WallConfig& wall, int rank, std::uint64_t seq, const RgbImage& tile) {
  char name[64];
  std::snprintf(name, sizeof name, "tile%d_seq%06llu.png", rank, static_cast<unsigned long long>(seq));
  std::string error;
  if (!writeImage((std::filesystem::path(opt.capture_dir) / name).string(), tile, error)) {
    std::fprintf(stderr, "[tile %d] capture failed: %s\n", rank, error.c_str());
  }
  const int n = wall.tileCount();
  const std::size_t bytes = tile.pixels.size();
  std::vector<std::uint8_t> all(rank == 0 ? bytes * n : 0);
  MPI_Request request;
  MPI_Igather(tile.pixels.data(), static_cast<int>(bytes), MPI_BYTE, all.data(), static_cast<int>(bytes),
              MPI_BYTE, 0, MPI_COMM_WORLD, &request);
  waitPolled(request);
  if (rank != 0) return;
  RgbImage image(wall.wallWidthPx(), wall.wallHeightPx(), 0);
  for (int t = 0; t < n; ++t) {
    RgbImage part(tile.width, tile.height);
    std::copy(all.begin() + static_cast<std::ptrdiff_t>(bytes * t),
              all.begin() + static_cast<std::ptrdiff_t>(bytes * (t + 1)), part.pixels.begin());
    blit(part, image, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t));
  }
  std::snprintf(name, sizeof name, "wall_seq%06llu.png", static_cast<unsigned long long>(seq));
  if (!writeImage((std::filesystem::path(opt.capture_dir) / name).string(), image, error)) {
    std::fprintf(stderr, "[tile 0] wall capture failed: %s\n", error.c_str());
  }
}

// Startup agreement: true only when every rank succeeded, so a rank that
// failed to start never leaves the others waiting in the frame collective.
bool allRanksOk(bool ok) {
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

int run(const Options& opt, int rank, int size) {
  const WallConfig wall = loadWallConfig(opt.wall_path);
  if (opt.stall_ms > 0.0 && opt.stall_rank >= size) {
    if (rank == 0) {
      std::fprintf(stderr, "tessera-server: --inject-stall-rank %d: valid ranks are 0..%d\n", opt.stall_rank,
                   size - 1);
    }
    return 1;
  }
  if (size != wall.tileCount()) {
    if (rank == 0) {
      std::fprintf(stderr,
                   "tessera-server: %s has %d tiles but %d MPI rank%s started; run `mpiexec -n %d "
                   "tessera-server ...`. (If you did start %d, your mpirun belongs to another MPI than "
                   "the one tessera-server was built with: use mpiexec.mpich.)\n",
                   opt.wall_path.c_str(), wall.tileCount(), size, size == 1 ? " was" : "s were",
                   wall.tileCount(), wall.tileCount());
    }
    return 1;
  }
  const TileConfig& tile = wall.tiles[rank];
  const int width = wall.tile_width_px, height = wall.tile_height_px;

  DisplayMode mode = tile.display.mode;
  if (opt.display == "headless") mode = DisplayMode::kHeadless;
  if (opt.display == "window") mode = DisplayMode::kWindow;
  std::unique_ptr<Platform> platform;
  if (mode == DisplayMode::kWindow) {
    WindowOptions w;
    w.title = "Tessera tile " + std::to_string(rank) + " (column " + std::to_string(tile.column) + ", row " +
              std::to_string(tile.row) + ")";
    w.monitor = tile.display.monitor;
    w.x = tile.display.position_px[0];
    w.y = tile.display.position_px[1];
    w.fullscreen = tile.display.fullscreen;
    platform = makeWindowPlatform(w);
    if (!platform) std::fprintf(stderr, "[tile %d] this build has no window support (TESSERA_WITH_GLFW=OFF)\n", rank);
  } else {
    platform = makeHeadlessPlatform();
  }
  std::string error;
  std::unique_ptr<TileScene> scene = chooseTileSceneKind(opt.scene).make(opt.scene, rank);
  bool ok = platform != nullptr;
  if (ok && !platform->init(width, height, error)) {
    std::fprintf(stderr, "[tile %d] %s platform: %s\n", rank, platform->name(), error.c_str());
    ok = false;
  }
  if (ok && !scene->init(width, height, error)) {
    std::fprintf(stderr, "[tile %d] %s\n", rank, error.c_str());
    ok = false;
  }
  if (ok && rank == 0 && !opt.scene.quiet) std::fprintf(stderr, "%s", scene->choices().c_str());
  // Agreed on below: one rank can fail where the others succeed.
  if (ok && !scene->load(error)) {
    std::fprintf(stderr, "[tile %d] %s\n", rank, error.c_str());
    ok = false;
  }
  if (!allRanksOk(ok)) {
    if (rank == 0) std::fprintf(stderr, "tessera-server: a tile failed to start (see above); all tiles exit\n");
    return 1;
  }

  const int thumb_factor = opt.thumb_factor > 0 ? opt.thumb_factor : autoThumbFactor(wall);
  proto::Hello hello;
  hello.tile = static_cast<std::uint32_t>(rank);
  hello.tile_count = static_cast<std::uint32_t>(wall.tileCount());
  hello.tile_width_px = static_cast<std::uint32_t>(width);
  hello.tile_height_px = static_cast<std::uint32_t>(height);
  hello.thumb_width_px = static_cast<std::uint32_t>((width + thumb_factor - 1) / thumb_factor);
  hello.thumb_height_px = static_cast<std::uint32_t>((height + thumb_factor - 1) / thumb_factor);
  ClientLink link(opt.client_host, opt.client_port, hello);
  if (rank == 0) {
    const proto::SceneBounds bounds = proto::sceneBoundsMessage(scene->bounds(), scene->triangleCount());
    if (bounds.triangles == 0 && scene->triangleCount() > 0) {
      std::fprintf(stderr, "[tile 0] the scene's bounds reach beyond +-%g m: the client is told none, and a view "
                   "it fits looks at the origin\n", proto::kMaxBoundsM);
    }
    if (!opt.scene.quiet) {
      std::fprintf(stderr, "[tile 0] scene bounds [%.9g, %.9g, %.9g] .. [%.9g, %.9g, %.9g] m; thumbnails 1/%d%s\n",
                   bounds.min.x, bounds.min.y, bounds.min.z, bounds.max.x, bounds.max.y, bounds.max.z,
                   thumb_factor, opt.thumb_factor > 0 ? "" : " (auto: they fill the mosaic view)");
    }
    link.announceSceneBounds(bounds);
  }
  link.start();

  FrameSync sync(MPI_COMM_WORLD);
  sync.setTimeoutMs(opt.peer_timeout_s * 1000.0);
  std::uint64_t frame = 0, drawn_session = 0, drawn_seq = 0;
  proto::CameraMsg drawn{};   // the camera of the last drawn frame
  bool have_pending = false;  // a drawn frame waits for its swap
  proto::FrameStats pending;
  double barrier_sum_ms = 0.0;
  std::uint64_t cameras_shared = 0;  // agreed cameras this rank lacked and got from another rank
  auto frame_start = Clock::now();
  for (;;) {
    const LinkState st = link.state();
    const bool close_requested = platform->pollCloseRequested();
    SyncInput in{st.session, st.latest_seq, st.quit || close_requested, kNoCapture};
    if (!opt.capture_dir.empty()) {
      in.capture_seq = link.firstCaptureAfter(st.session, st.session == drawn_session ? drawn_seq : 0);
    }
    const SyncResult agreed = sync.exchange(in);
    if (agreed.timed_out) {
      // A rank that died leaves the collective pending for good (MPI has no
      // way back from that); mpiexec normally kills the others itself. Exit
      // without MPI_Finalize, which would wait for the dead rank too.
      std::fprintf(stderr,
                   "[tile %d] the frame collective did not complete within %g s (--peer-timeout): another "
                   "rank died or hangs; exiting\n",
                   rank, opt.peer_timeout_s);
      std::fflush(stderr);
      std::_Exit(3);
    }

    if (have_pending) {  // frame N: past the barrier, swap and report
      scene->present(*platform);
      pending.barrier_ms = static_cast<float>(agreed.wait_ms);
      pending.frame_ms = static_cast<float>(msSince(frame_start));
      barrier_sum_ms += agreed.wait_ms;
      link.sendStats(pending, drawn_session);
      have_pending = false;
    }
    if (agreed.quit) break;
    const bool is_new = agreed.ready && (agreed.session != drawn_session || agreed.seq != drawn_seq);
    if (!is_new) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }

    // Frame N+1.
    frame_start = Clock::now();
    const double cpu_start_ms = processCpuMs();
    proto::CameraMsg cam{};
    const bool have_camera = link.camera(agreed.session, agreed.seq, cam);
    const FrameSync::ShareResult shared = sync.share(have_camera, &cam, static_cast<int>(sizeof cam));
    if (shared.timed_out) {
      std::fprintf(stderr, "[tile %d] the other ranks did not share the camera within %g s (--peer-timeout); "
                   "exiting\n", rank, opt.peer_timeout_s);
      std::fflush(stderr);
      std::_Exit(3);
    }
    if (!have_camera && shared.root >= 0) ++cameras_shared;
    if (shared.none_had) {
      // No rank holds the agreed camera any more: impossible while the rank
      // whose latest camera was the minimum keeps its history. Every tile
      // redraws its last camera and reports that seq, so the client sees it.
      std::fprintf(stderr, "[tile %d] camera %llu of session %llu is held by no rank; redrawing camera %llu\n", rank,
                   static_cast<unsigned long long>(agreed.seq), static_cast<unsigned long long>(agreed.session),
                   static_cast<unsigned long long>(drawn.seq));
      cam = drawn;
    }
    // Decided from reduced values only, so every rank enters capture() alike.
    const bool want_capture = !opt.capture_dir.empty() && agreed.capture_seq <= agreed.seq;
    const double sync_ms = msSince(frame_start);

    // Counted as drawing time: to the statistics it is a tile that draws slowly.
    const bool stalled = opt.stall_ms > 0.0 && rank == opt.stall_rank && frame >= opt.stall_first &&
                         frame - opt.stall_first < opt.stall_count;
    if (stalled) std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(opt.stall_ms));

    pending = {};
    const double shown_s = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
    // With a frame-rate cap, what is left of the frame (less a tenth for the
    // readback and the barrier) may go to waiting for geometry and drawing
    // again instead of sleeping at the end.
    double slack_ms = 0.0;
    if (opt.max_fps > 0.0) slack_ms = std::max(0.0, 0.9 * (1000.0 / opt.max_fps - msSince(frame_start)));
    scene->draw(TileFrame{wall, cam.camera, rank, shown_s, slack_ms}, pending);
    const auto t_read = Clock::now();
    scene->finish(pending);
    if (stalled) pending.draw_ms += static_cast<float>(opt.stall_ms);
    const bool want_thumb = link.thumbnailWanted();
    RgbImage pixels;
    if (want_thumb || want_capture) pixels = scene->readback();
    const double readback_ms = msSince(t_read);
    if (want_capture) capture(opt, wall, rank, agreed.seq, pixels);
    if (want_thumb) link.offerThumbnail(std::move(pixels), thumb_factor, frame, cam.seq, agreed.session);

    pending.tile = static_cast<std::uint32_t>(rank);
    pending.frame = frame;
    pending.seq = cam.seq;
    pending.sync_ms = static_cast<float>(sync_ms);
    pending.readback_ms = static_cast<float>(readback_ms);
    // From the camera to the finished image, not the barrier's polling.
    pending.cpu_ms = static_cast<float>(processCpuMs() - cpu_start_ms);
    have_pending = true;
    ++frame;
    drawn_session = agreed.session;
    drawn_seq = agreed.seq;
    drawn = cam;

    if (opt.max_fps > 0.0) {
      const double budget_ms = 1000.0 / opt.max_fps;
      const double used_ms = msSince(frame_start);
      if (used_ms < budget_ms) {
        std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(budget_ms - used_ms));
      }
    }
  }
  link.stop(2000);
  if (!opt.scene.quiet) {
    rusage ru{};
    ::getrusage(RUSAGE_SELF, &ru);
    std::fprintf(stderr, "[tile %d] exiting after %llu frames, mean barrier wait %.3f ms, thumbnails sent %llu, "
                 "dropped %llu, cameras taken from another rank %llu, peak resident memory %.1f MiB\n", rank,
                 static_cast<unsigned long long>(frame), frame ? barrier_sum_ms / frame : 0.0,
                 static_cast<unsigned long long>(link.thumbnailsSent()),
                 static_cast<unsigned long long>(link.thumbnailsDropped()),
                 static_cast<unsigned long long>(cameras_shared), static_cast<double>(ru.ru_maxrss) / 1024.0);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef __GLIBC__
  // llvmpipe allocates and frees its binning memory every frame. Once glibc's
  // adaptive mmap threshold sits low (it depends on what was freed earlier),
  // those blocks are mapped and unmapped each frame and every page faults
  // anew: measured 4-8x slower draws. Fixed thresholds keep them in the heap.
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);

  Options opt;
  CLI::App app{
      "tessera-server: one tile server of a Tessera display wall. Start one rank per tile with the\n"
      "mpiexec of the MPI it was built with, e.g.\n"
      "  mpiexec -n 4 tessera-server --wall config/wall_2x2.json --client 127.0.0.1:7450\n"
      "Each rank connects to tessera-client, draws its tile of the camera all ranks agreed on,\n"
      "and swaps after a barrier shared by all ranks."};
  app.add_option("--wall", opt.wall_path, "Wall configuration (JSON), see config/")->required()->check(CLI::ExistingFile);
  app.add_option("--client", opt.client, "Address of tessera-client, HOST:PORT")->capture_default_str();
  addSceneOptions(app, opt.scene.source);
  std::string thumb_factor = "auto";
  app.add_option("--thumb-factor", thumb_factor,
                 "Thumbnails are the tile downsampled by this factor, 1..64, or auto: the largest whose "
                 "mosaic still fills the client's mosaic view (about 1280x800 with the wall's aspect) at 1:1 "
                 "or better (2 for 2x2 tiles of 1280x1024, 1 for small tiles)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            if (text == "auto") return {};
            char* end = nullptr;
            const long f = std::strtol(text.c_str(), &end, 10);
            if (!text.empty() && *end == '\0' && f >= 1 && f <= 64) return {};
            return "--thumb-factor must be auto or an integer in 1..64, got \"" + text + "\"";
          },
          "auto|1..64"))
      ->capture_default_str();
  app.add_option("--max-fps", opt.max_fps, "Frame-rate cap in frames per second (0: none)")->capture_default_str();
  app.add_option("--capture-dir", opt.capture_dir,
                 "Write full-resolution tiles and the gathered wall image of camera frames the client marks "
                 "for capture into this folder");
  app.add_option("--display", opt.display, "Where tiles are shown: config (as the wall file says), headless, window")
      ->check(CLI::IsMember({"config", "headless", "window"}))->capture_default_str();
  app.add_option("--chunk-triangles", opt.scene.chunk_triangles, "Triangles per culling chunk")->capture_default_str();
  app.add_flag("--quiet", opt.scene.quiet, "Print errors only");
  std::string back_faces = "auto";
  app.add_option("--back-faces", back_faces,
                 "Back faces (triangles wound clockwise on screen), in both the in-memory and the out-of-core "
                 "paths: draw (both sides, any data), cull (closed surfaces seen from outside), auto (" +
                     backFacesChoice(BackFaces::kAuto) + ")")
      ->check(CLI::IsMember({"auto", "cull", "draw"}))->capture_default_str();
  std::string stall_frames;
  const auto testing = app.add_option_group("testing", "Fault injection, for tests of the wall");
  testing->add_option("--inject-stall-ms", opt.stall_ms,
                      "Testing aid: one rank sleeps this long after drawing each stalled frame, so the other "
                      "tiles wait for it at the barrier (0: never)")
      ->check(CLI::Range(0.0, 600000.0))->capture_default_str();
  testing->add_option("--inject-stall-frames", stall_frames,
                      "Testing aid: the frames to stall, FIRST:COUNT (frame numbers of this server run, from 0; "
                      "default 0:1000000000 with --inject-stall-ms)");
  app.add_option("--peer-timeout", opt.peer_timeout_s,
                 "Exit (status 3) when the other ranks have not met this rank at the frame barrier for this "
                 "many seconds: a rank died or hangs and the launcher left this one running (mpiexec.mpich "
                 "kills the others itself unless -disable-auto-cleanup). 0: wait for ever")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  testing->add_option("--inject-stall-rank", opt.stall_rank, "Testing aid: the rank that stalls")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  std::string weak_front = "none";
  testing->add_option("--inject-weak-front", weak_front,
                      "Testing aid: approximate visibility fills its budget from a worse front, for negative "
                      "controls: stop (in mean ray contribution order, stopped at the first node over the "
                      "budget), node-order (no priority rays: the front in node order), none")
      ->check(CLI::IsMember({"none", "stop", "node-order"}))->capture_default_str();
  DatasetTileSettings& ds = opt.scene.dataset;
  const auto group = app.add_option_group("out-of-core", "Drawing a dataset built by tessera-build");
  group->add_option("--dataset", ds.dataset_dir,
                    "Dataset directory (tessera-build) to draw out of core, instead of --mesh or the plant")
      ->check(CLI::ExistingDirectory);
  double cache_mb = static_cast<double>(ds.cache_bytes >> 20), gpu_mb = static_cast<double>(ds.gpu_bytes >> 20);
  double prefetch_mb = 2.0, upload_mb = static_cast<double>(ds.upload_bytes_per_frame >> 20);
  std::string visibility = "auto", lod = "auto", cones = "auto", box_test = "flags", prefetch = "on",
              predictor = "quadratic";
  group->add_option("--cache-mb", cache_mb, "CPU geometry cache (decoded levels), MiB; never exceeded")
      ->check(CLI::Range(1.0, 1e7))->capture_default_str();
  group->add_option("--gpu-mb", gpu_mb, "GPU arena for drawable levels, MiB")
      ->check(CLI::Range(1.0, 1e7))->capture_default_str();
  group->add_option("--upload-mb-per-frame", upload_mb, "Bytes uploaded to the GPU per frame at most, MiB")
      ->check(CLI::Range(0.0, 1e7))->capture_default_str();
  group->add_option("--error-px", ds.threshold_px, "Largest projected geometric error on screen, pixels")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  group->add_option("--triangle-budget", ds.triangle_budget,
                    "Triangles per tile and frame: approximate visibility fills it, the most visible per "
                    "triangle first (0: none); with conservative visibility what is drawn before the box tests "
                    "(0: 500000)")->capture_default_str();
  group->add_option("--coarse-share", ds.coarse_share,
                    "Approximate visibility: share of the triangle budget kept for the nodes the rest leaves out, "
                    "each drawn at its coarsest level while the budget allows (0, or --lod off: left out)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  group->add_option("--visibility", visibility,
                    "auto (conservative cPLP, occlusion tests dropped if they cull under 5%), conservative, "
                    "approximate (PLP to the triangle budget, no tests), frustum (frustum culling only)")
      ->check(CLI::IsMember({"auto", "conservative", "approximate", "frustum"}))->capture_default_str();
  group->add_option("--box-test", box_test, "Image-space box tests: flags (one draw writes flags) or queries")
      ->check(CLI::IsMember({"flags", "queries"}))->capture_default_str();
  group->add_option("--lod", lod, "Levels of detail: auto (off when the finest levels fit the budgets), on, off")
      ->check(CLI::IsMember({"auto", "on", "off"}))->capture_default_str();
  group->add_option("--cone-culling", cones,
                    "Leaves whose faces all turn away from the eye (normal cones): on (neither read nor drawn: "
                    "one-sided data), off, or auto: as on with --back-faces cull, off with draw, and with auto "
                    "selected as usual but left out of the main pass (whose culling would draw nothing of them) "
                    "and drawn in the back pass, whose probe still finds them")
      ->check(CLI::IsMember({"auto", "on", "off"}))->capture_default_str();
  group->add_option("--prefetch", prefetch, "Look-ahead prefetching: on or off")
      ->check(CLI::IsMember({"on", "off"}))->capture_default_str();
  group->add_option("--predictor", predictor, "Camera prediction for prefetching: quadratic or linear")
      ->check(CLI::IsMember({"quadratic", "linear"}))->capture_default_str();
  group->add_option("--prefetch-frames", ds.prefetch_frames_ahead, "Frames predicted ahead")
      ->check(CLI::Range(1, 64))->capture_default_str();
  group->add_option("--prefetch-mb-per-frame", prefetch_mb, "Prefetch reads started per frame at most, MiB")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  group->add_option("--fetch-threads", ds.fetch_threads, "Threads reading the dataset")
      ->check(CLI::Range(1u, 64u))->capture_default_str();
  group->add_option("--fetch-wait-ms", ds.max_fetch_wait_ms,
                    "Wait up to this long per frame for wanted geometry (0: never, draw coarser: a stall)")
      ->check(CLI::Range(0.0, 1e7))->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = rank == 0 ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 1);
    MPI_Finalize();
    return code;
  }
  opt.thumb_factor = thumb_factor == "auto" ? 0 : static_cast<int>(std::strtol(thumb_factor.c_str(), nullptr, 10));
  opt.stall_first = 0;
  opt.stall_count = opt.stall_ms > 0.0 ? 1000000000ull : 0;
  if (!stall_frames.empty()) {
    const auto colon = stall_frames.find(':');
    char* end_first = nullptr;
    char* end_count = nullptr;
    const std::string first = stall_frames.substr(0, colon);
    const std::string count = colon == std::string::npos ? "" : stall_frames.substr(colon + 1);
    const unsigned long long f = std::strtoull(first.c_str(), &end_first, 10);
    const unsigned long long c = std::strtoull(count.c_str(), &end_count, 10);
    if (first.empty() || count.empty() || *end_first != '\0' || *end_count != '\0' || first[0] == '-' ||
        count[0] == '-') {
      if (rank == 0) {
        std::fprintf(stderr, "tessera-server: --inject-stall-frames must be FIRST:COUNT (two non-negative "
                     "integers, e.g. 30:20), got \"%s\"\n", stall_frames.c_str());
      }
      MPI_Finalize();
      return 1;
    }
    opt.stall_first = f;
    opt.stall_count = c;
  }
  ds.back_faces = *parseBackFaces(back_faces);  // checked by CLI::IsMember
  ds.cache_bytes = static_cast<std::uint64_t>(cache_mb * (1 << 20));
  ds.gpu_bytes = static_cast<std::uint64_t>(gpu_mb * (1 << 20));
  ds.upload_bytes_per_frame = static_cast<std::uint64_t>(upload_mb * (1 << 20));
  ds.prefetch_bytes_per_frame = static_cast<std::uint64_t>(prefetch_mb * (1 << 20));
  ds.lod = lod == "on" ? AutoSwitch::kOn : lod == "off" ? AutoSwitch::kOff : AutoSwitch::kAuto;
  ds.cone_culling = cones == "on" ? AutoSwitch::kOn : cones == "off" ? AutoSwitch::kOff : AutoSwitch::kAuto;
  ds.occlusion = visibility == "conservative" ? AutoSwitch::kOn
                 : visibility == "frustum"    ? AutoSwitch::kOff
                                              : AutoSwitch::kAuto;
  ds.approximate_only = visibility == "approximate";
  ds.stop_at_budget = weak_front == "stop";
  if (weak_front == "node-order") ds.ray_fraction = 0.0;
  ds.box_test = box_test == "queries" ? BoxTestMethod::kOcclusionQueries : BoxTestMethod::kFlagDraw;
  ds.prefetch = prefetch == "on";
  ds.predictor = predictor == "linear" ? selection::PredictorKind::kLinear : selection::PredictorKind::kQuadratic;
  {
    const auto colon = opt.client.rfind(':');
    const std::string port = colon == std::string::npos ? "" : opt.client.substr(colon + 1);
    char* end = nullptr;
    const long value = port.empty() ? 0 : std::strtol(port.c_str(), &end, 10);
    if (colon == 0 || port.empty() || *end != '\0' || value < 1 || value > 65535) {
      if (rank == 0) {
        std::fprintf(stderr, "tessera-server: --client must be HOST:PORT with a port in 1..65535, got \"%s\"\n",
                     opt.client.c_str());
      }
      MPI_Finalize();
      return 1;
    }
    opt.client_host = opt.client.substr(0, colon);
    opt.client_port = static_cast<std::uint16_t>(value);
  }
  if (!opt.capture_dir.empty()) std::filesystem::create_directories(opt.capture_dir);

  int code = 1;
  try {
    code = run(opt, rank, size);
  } catch (const ConfigError& e) {
    // Every rank reads the same wall file: one message is enough.
    if (rank == 0) std::fprintf(stderr, "tessera-server: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[tile %d] tessera-server: %s\n", rank, e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  MPI_Finalize();
  return code;
}
