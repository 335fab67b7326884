// tessera-server: one MPI rank per wall tile (server/tile_server.h runs it).
// This file is the process around it: MPI, and the command line parsed into
// TileServerOptions; every option's text is here.
#include <mpi.h>

#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "common/wall.h"
#include "input/scene_source.h"
#include "render/back_faces.h"
#include "render/point_renderer.h"
#include "server/dataset_tile.h"
#include "server/tile_server.h"

using namespace tessera;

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

  TileServerOptions opt;
  std::string client = "127.0.0.1:7450";
  CLI::App app{
      "tessera-server: one tile server of a Tessera display wall. Start one rank per tile with the\n"
      "mpiexec of the MPI it was built with, e.g.\n"
      "  mpiexec -n 4 tessera-server --wall config/wall_2x2.json --client 127.0.0.1:7450\n"
      "Each rank connects to tessera-client, draws its tile of the camera all ranks agreed on,\n"
      "and swaps after a barrier shared by all ranks."};
  app.add_option("--wall", opt.wall_path, "Wall configuration (JSON), see config/")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--client", client, "Address of tessera-client, HOST:PORT")->capture_default_str();
  addConfigOption(app);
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
  app.add_option("--target-fps", opt.target_fps,
                 "Hold the wall at this many frames per second (0: no target): every frame of a dataset for a "
                 "moving camera takes its LOD threshold from the slowest tile's last frame (the same on every "
                 "tile), coarser when that was slower than the target, finer when faster, between 0.25 and "
                 "1024 px, starting at --error-px; the frame rate is capped there too (unless --max-fps); "
                 "--lod auto means on")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  app.add_option("--capture-dir", opt.capture_dir,
                 "Write full-resolution tiles and the gathered wall image of camera frames the client marks "
                 "for capture into this folder");
  app.add_option("--secret", opt.secret_path,
                 "A key file shared with tessera-client --secret (readable by its owner only, at least 16 bytes, "
                 "e.g. from `openssl rand -hex 32`): client and tiles prove it to each other before any frame, "
                 "and a client that cannot is refused")
      ->type_name("FILE");
  app.add_option("--display", opt.display, "Where tiles are shown: config (as the wall file says), headless, window")
      ->check(CLI::IsMember({"config", "headless", "window"}))
      ->capture_default_str();
  app.add_option("--chunk-triangles", opt.scene.chunk_triangles, "Triangles per culling chunk")->capture_default_str();
  std::string renderer = "gl";
  app.add_option("--renderer", renderer,
                 "What makes the tiles' pixels: gl (OpenGL through the platform's context) or embree (ray-traced "
                 "on the CPU: a scene in memory, or a dataset with each level's BVH built as it arrives)")
      ->check(CLI::IsMember({"gl", "embree"}))
      ->capture_default_str();
  app.add_option("--render-threads", opt.render_threads,
                 "Threads each rank ray-traces with under --renderer embree (Embree's own threads too); 0: the "
                 "host's cores shared among its ranks, at least 1 each. A warning says when the ranks on a host "
                 "run more threads than it has cores")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_flag("--quiet", opt.scene.quiet, "Print errors only");
  std::string back_faces = "auto";
  app.add_option("--back-faces", back_faces,
                 "Back faces (triangles wound clockwise on screen), in both the in-memory and the out-of-core "
                 "paths: draw (both sides, any data), cull (closed surfaces seen from outside), auto (" +
                     backFacesChoice(BackFaces::kAuto) + ")")
      ->check(CLI::IsMember({"auto", "cull", "draw"}))
      ->capture_default_str();
  std::string stall_frames;
  const auto testing = app.add_option_group("testing", "Fault injection, for tests of the wall");
  testing
      ->add_option("--inject-stall-ms", opt.stall_ms,
                   "Testing aid: one rank sleeps this long after drawing each stalled frame, so the other "
                   "tiles wait for it at the barrier (0: never)")
      ->check(CLI::Range(0.0, 600000.0))
      ->capture_default_str();
  testing->add_option("--inject-stall-frames", stall_frames,
                      "Testing aid: the frames to stall, FIRST:COUNT (frame numbers of this server run, from 0; "
                      "default 0:1000000000 with --inject-stall-ms)");
  app.add_option("--peer-timeout", opt.peer_timeout_s,
                 "Exit (status 3) when the other ranks have not met this rank at the frame barrier for this "
                 "many seconds: a rank died or hangs and the launcher left this one running (mpiexec.mpich "
                 "kills the others itself unless -disable-auto-cleanup). 0: wait for ever")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  testing->add_option("--inject-stall-rank", opt.stall_rank, "Testing aid: the rank that stalls")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  std::string weak_front = "none";
  testing
      ->add_option("--inject-weak-front", weak_front,
                   "Testing aid: approximate visibility fills its budget from a worse front, for negative "
                   "controls: stop (in mean ray contribution order, stopped at the first node over the "
                   "budget), node-order (no priority rays: the front in node order), none")
      ->check(CLI::IsMember({"none", "stop", "node-order"}))
      ->capture_default_str();
  DatasetTileSettings& ds = opt.scene.dataset;
  const auto group = app.add_option_group("out-of-core", "Drawing a dataset built by tessera-build");
  group
      ->add_option("--dataset", ds.dataset_dir,
                   "Dataset directory (tessera-build) to draw out of core, instead of --mesh or the plant")
      ->check(CLI::ExistingDirectory);
  double cache_mb = static_cast<double>(ds.cache_bytes >> 20), gpu_mb = static_cast<double>(ds.gpu_bytes >> 20);
  double prefetch_mb = 2.0, upload_mb = static_cast<double>(ds.upload_bytes_per_frame >> 20);
  std::string visibility = "auto", lod = "auto", cones = "auto", box_test = "flags", prefetch = "on",
              predictor = "quadratic";
  auto* cache_opt =
      group
          ->add_option("--cache-mb", cache_mb,
                       "CPU geometry cache (decoded levels), MiB; never exceeded. Under --renderer embree it holds "
                       "their BVHs and defaults to --cache-mb and --gpu-mb together (no GPU arena: the same memory "
                       "a GL server takes)")
          ->check(CLI::Range(1.0, 1e7))
          ->capture_default_str();
  group->add_option("--gpu-mb", gpu_mb, "GPU arena for drawable levels, MiB")
      ->check(CLI::Range(1.0, 1e7))
      ->capture_default_str();
  group->add_option("--upload-mb-per-frame", upload_mb, "Bytes uploaded to the GPU per frame at most, MiB")
      ->check(CLI::Range(0.0, 1e7))
      ->capture_default_str();
  group->add_option("--error-px", ds.threshold_px, "Largest projected geometric error on screen, pixels")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  group
      ->add_option("--triangle-budget", ds.triangle_budget,
                   "Triangles per tile and frame: approximate visibility fills it, the most visible per "
                   "triangle first (0: none); with conservative visibility what is drawn before the box tests "
                   "(0: 500000)")
      ->capture_default_str();
  group
      ->add_option("--point-budget", ds.point_budget,
                   "A point dataset: points per tile and frame; a frame that wants more is drawn at a larger "
                   "error threshold, the smallest (within 10%) that fits, each tile on its own (0: none; not at "
                   "rest, where the exact image is drawn)")
      ->capture_default_str();
  group
      ->add_option("--coarse-share", ds.coarse_share,
                   "Approximate visibility: share of the triangle budget kept for the nodes the rest leaves out, "
                   "each drawn at its coarsest level while the budget allows (0, or --lod off: left out)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  group
      ->add_option("--visibility", visibility,
                   "auto (conservative cPLP, occlusion tests dropped if they cull under 5%), conservative, "
                   "approximate (PLP to the triangle budget, no tests), frustum (frustum culling only)")
      ->check(CLI::IsMember({"auto", "conservative", "approximate", "frustum"}))
      ->capture_default_str();
  group->add_option("--box-test", box_test, "Image-space box tests: flags (one draw writes flags) or queries")
      ->check(CLI::IsMember({"flags", "queries"}))
      ->capture_default_str();
  group->add_option("--lod", lod, "Levels of detail: auto (off when the finest levels fit the budgets), on, off")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  group
      ->add_option("--cone-culling", cones,
                   "Leaves whose faces all turn away from the eye (normal cones): on (neither read nor drawn: "
                   "one-sided data), off, or auto: as on with --back-faces cull, off with draw, and with auto "
                   "selected as usual but left out of the main pass (whose culling would draw nothing of them) "
                   "and drawn in the back pass, whose probe still finds them")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  group->add_option("--prefetch", prefetch, "Look-ahead prefetching: on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  group->add_option("--predictor", predictor, "Camera prediction for prefetching: quadratic or linear")
      ->check(CLI::IsMember({"quadratic", "linear"}))
      ->capture_default_str();
  group->add_option("--prefetch-frames", ds.prefetch_frames_ahead, "Frames predicted ahead")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  group->add_option("--prefetch-mb-per-frame", prefetch_mb, "Prefetch reads started per frame at most, MiB")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  group->add_option("--fetch-threads", ds.fetch_threads, "Threads reading the dataset")
      ->check(CLI::Range(1u, 64u))
      ->capture_default_str();
  group
      ->add_option("--fetch-wait-ms", ds.max_fetch_wait_ms,
                   "Wait up to this long per frame for wanted geometry (0: never, draw coarser: a stall)")
      ->check(CLI::Range(0.0, 1e7))
      ->capture_default_str();
  std::string refine_at_rest = "on";
  group
      ->add_option("--refine-at-rest", refine_at_rest,
                   "While the camera rests (no newer camera for twice the wall's recent idle time between "
                   "cameras, at least 100 ms), draw it again frame after frame with the exact image's settings (the "
                   "finest levels, "
                   "conservative visibility, no budget), each frame waiting up to 1 s for its geometry, until every "
                   "tile's image is exact or stops improving; a newer camera ends it at once: on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  PointStyleOptions& po = opt.scene.points;
  const auto points = app.add_option_group("points", "Drawing a point dataset (tessera-build of a point cloud)");
  points
      ->add_option("--splats", po.splats,
                   "opaque (depth-tested discs, oriented where the points have normals), additive (cumulative "
                   "blending of scattered data), blended (semi-transparent discs sorted back to front) or auto "
                   "(additive for scattered data, else opaque)")
      ->check(CLI::IsMember({"auto", "opaque", "additive", "blended"}))
      ->capture_default_str();
  points->add_option("--color-map", po.color_map, "colour map of the scalar: viridis, inferno, coolwarm or grey")
      ->capture_default_str();
  points->add_option("--scalar-range", po.scalar_range,
                     "MIN,MAX of the scalar the colour map spans (default: the dataset's range)");
  points->add_option("--exposure", po.exposure, "additive splats: the light one input point's splat adds")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  points->add_option("--opacity", po.opacity, "blended splats: the opacity of one input point's splat")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  points->add_option("--splat-scale", po.splat_scale, "every splat's radius times this")
      ->check(CLI::Range(1e-3, 1e3))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = 2;
    if (!reportConfigError(app, e, rank == 0 ? "tessera-server" : nullptr)) {
      code = rank == 0 ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 1);
    }
    MPI_Finalize();
    return code;
  }
  if (float lo = 0, hi = 0; !po.scalar_range.empty() && !parseScalarRange(po.scalar_range, lo, hi)) {
    if (rank == 0) {
      std::fprintf(stderr, "tessera-server: --scalar-range %s: expected MIN,MAX with MIN < MAX, e.g. 0,1\n",
                   po.scalar_range.c_str());
    }
    MPI_Finalize();
    return 2;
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
        std::fprintf(stderr,
                     "tessera-server: --inject-stall-frames must be FIRST:COUNT (two non-negative "
                     "integers, e.g. 30:20), got \"%s\"\n",
                     stall_frames.c_str());
      }
      MPI_Finalize();
      return 1;
    }
    opt.stall_first = f;
    opt.stall_count = c;
  }
  opt.scene.renderer = renderer == "embree" ? TileRenderer::kEmbree : TileRenderer::kGl;
  ds.back_faces = *parseBackFaces(back_faces);  // checked by CLI::IsMember
  // A traced tile has no arena: by default its cache takes the arena's share too.
  if (opt.scene.renderer == TileRenderer::kEmbree && cache_opt->count() == 0) cache_mb += gpu_mb;
  ds.cache_bytes = static_cast<std::uint64_t>(cache_mb * (1 << 20));
  ds.gpu_bytes = static_cast<std::uint64_t>(gpu_mb * (1 << 20));
  ds.upload_bytes_per_frame = static_cast<std::uint64_t>(upload_mb * (1 << 20));
  ds.prefetch_bytes_per_frame = static_cast<std::uint64_t>(prefetch_mb * (1 << 20));
  ds.lod = lod == "on" ? AutoSwitch::kOn : lod == "off" ? AutoSwitch::kOff : AutoSwitch::kAuto;
  if (opt.target_fps > 0.0 && ds.lod == AutoSwitch::kAuto) ds.lod = AutoSwitch::kOn;  // the target's knob
  ds.cone_culling = cones == "on" ? AutoSwitch::kOn : cones == "off" ? AutoSwitch::kOff : AutoSwitch::kAuto;
  ds.occlusion = visibility == "conservative" ? AutoSwitch::kOn
                 : visibility == "frustum"    ? AutoSwitch::kOff
                                              : AutoSwitch::kAuto;
  ds.approximate_only = visibility == "approximate";
  ds.stop_at_budget = weak_front == "stop";
  if (weak_front == "node-order") ds.ray_fraction = 0.0;
  ds.box_test = box_test == "queries" ? BoxTestMethod::kOcclusionQueries : BoxTestMethod::kFlagDraw;
  ds.prefetch = prefetch == "on";
  opt.refine_at_rest = refine_at_rest == "on";
  ds.predictor = predictor == "linear" ? selection::PredictorKind::kLinear : selection::PredictorKind::kQuadratic;
  {
    const auto colon = client.rfind(':');
    const std::string port = colon == std::string::npos ? "" : client.substr(colon + 1);
    char* end = nullptr;
    const long value = port.empty() ? 0 : std::strtol(port.c_str(), &end, 10);
    if (colon == 0 || port.empty() || *end != '\0' || value < 1 || value > 65535) {
      if (rank == 0) {
        std::fprintf(stderr, "tessera-server: --client must be HOST:PORT with a port in 1..65535, got \"%s\"\n",
                     client.c_str());
      }
      MPI_Finalize();
      return 1;
    }
    opt.client_host = client.substr(0, colon);
    opt.client_port = static_cast<std::uint16_t>(value);
  }
  if (!opt.capture_dir.empty()) std::filesystem::create_directories(opt.capture_dir);

  int code = 1;
  try {
    code = runTileServer(opt, rank, size);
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
