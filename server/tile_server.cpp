// The tile server's frame loop (tile_server.h): the startup agreement, then
// per frame the collective (swap barrier and camera agreement, seeds/000
// ch. 5.3), the swap, the statistics and the next frame's draw. Cost per
// frame besides the drawing: one polled MPI_Iallreduce (tens of µs), one
// camera broadcast when a rank lacks it, a readback when a thumbnail or a
// capture is wanted.
#include "server/tile_server.h"

#include <mpi.h>

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "auth/shared_secret.h"
#include "common/clock.h"
#include "common/thumbnail_factor.h"
#include "common/wall.h"
#include "projector/final_pass.h"
#include "render/platform.h"
#include "server/client_link.h"
#include "server/frame_rate_target.h"
#include "server/frame_sync.h"
#include "server/image_presenter.h"
#include "server/wall_capture.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

// CPU time of the whole process (every thread: fetches, the GL driver's), ms.
double processCpuMs() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Startup agreement: true only when every rank succeeded, so a rank that
// failed to start never leaves the others waiting in the frame collective.
bool allRanksOk(bool ok) {
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

// A rank that died leaves the collectives pending for good (MPI has no way
// back from that); mpiexec normally kills the others itself. Exits with
// status 3 without MPI_Finalize, which would wait for the dead rank too.
[[noreturn]] void exitOnPeerTimeout(int rank, const char* what, double timeout_s) {
  std::fprintf(stderr, "[tile %d] %s within %g s (--peer-timeout): another rank died or hangs; exiting\n", rank, what,
               timeout_s);
  std::fflush(stderr);
  std::_Exit(3);
}

// The threads of a CPU renderer for this rank: `requested`, or for 0 the
// cores of this host shared among the ranks on it (those that share its
// memory, MPI_COMM_TYPE_SHARED), at least 1. The first rank of each host
// warns when its ranks run more threads than it has cores. A collective:
// every rank calls it.
void resolveRenderThreads(int requested, int rank, bool quiet, TileSceneOptions& scene) {
  MPI_Comm host = MPI_COMM_NULL;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &host);
  int host_ranks = 1, host_rank = 0;
  MPI_Comm_size(host, &host_ranks);
  MPI_Comm_rank(host, &host_rank);
  MPI_Comm_free(&host);
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (requested > 0) {
    scene.render_threads = requested;
    scene.render_threads_reason = "--render-threads " + std::to_string(requested);
  } else {
    scene.render_threads = std::max(1, cores / host_ranks);
    scene.render_threads_reason = "auto: " + std::to_string(cores) + " cores / " + std::to_string(host_ranks) +
                                  " rank" + (host_ranks == 1 ? "" : "s") + " on this host";
  }
  const long long total = static_cast<long long>(host_ranks) * scene.render_threads;
  if (host_rank == 0 && !quiet && total > cores) {
    std::fprintf(stderr,
                 "[tile %d] warning: %d rank%s on this host x %d render thread%s = %lld threads on its %d cores: "
                 "they take turns (%s)\n",
                 rank, host_ranks, host_ranks == 1 ? "" : "s", scene.render_threads,
                 scene.render_threads == 1 ? "" : "s", total, cores,
                 requested > 0 ? "lower --render-threads, or start fewer ranks on a host"
                               : "start fewer ranks on a host");
  }
}

// The camera rests once no newer camera came, after the last swap, for
// twice the recent idle time before a new camera (the median over the last
// kPaceFrames moving frames of the time from the swap before each to its
// start), and for at least kMinRestMs. A client that sends a camera after
// each frame leaves the wall idle for a few milliseconds between them; one
// that sends at a steady rate the same time every frame: neither looks at
// rest between two cameras.
constexpr double kMinRestMs = 100.0;
// The LOD thresholds a frame-rate target chooses from, pixels.
constexpr double kTargetMinPx = 0.25, kTargetMaxPx = 1024.0;
constexpr std::size_t kPaceFrames = 8;

class CameraPace {
 public:
  // A frame for a camera that moved starts `idle_ms` after the last swap.
  void movingFrameStarted(double idle_ms) {
    idle_ms_.push_back(idle_ms);
    if (idle_ms_.size() > kPaceFrames) idle_ms_.pop_front();
  }
  double restAfterMs() const {
    if (idle_ms_.empty()) return kMinRestMs;
    std::vector<double> sorted(idle_ms_.begin(), idle_ms_.end());
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    return std::max(kMinRestMs, 2.0 * sorted[sorted.size() / 2]);
  }

 private:
  std::deque<double> idle_ms_;
};

bool sameCamera(const Camera& a, const Camera& b) {
  return a.position == b.position && a.orientation == b.orientation && a.fov_y_rad == b.fov_y_rad &&
         a.near_m == b.near_m && a.far_m == b.far_m;
}

// A tile with a stereo layout draws twice a frame: the second eye's figures
// added to the first's (its times and counts), the residency as it ended.
void addEyeStats(proto::FrameStats& into, const proto::FrameStats& eye) {
  into.triangles += eye.triangles;
  into.chunks_drawn += eye.chunks_drawn;
  into.chunks_total += eye.chunks_total;
  into.cull_ms += eye.cull_ms;
  into.draw_ms += eye.draw_ms;
  into.nodes_visible += eye.nodes_visible;
  into.nodes_drawn += eye.nodes_drawn;
  into.stalls += eye.stalls;
  into.cache_hits += eye.cache_hits;
  into.cache_misses += eye.cache_misses;
  into.bytes_demand += eye.bytes_demand;
  into.bytes_prefetch += eye.bytes_prefetch;
  into.resident_bytes = eye.resident_bytes;
  into.visibility_ms += eye.visibility_ms;
  into.fetch_wait_ms += eye.fetch_wait_ms;
  into.late_draws += eye.late_draws;
  if (into.back_pixels >= 0 && eye.back_pixels >= 0) into.back_pixels += eye.back_pixels;
  into.refine &= eye.refine | ~proto::kRefineExact;  // exact when both eyes are
  into.lod_px = std::max(into.lod_px, eye.lod_px);
}

// Both eyes' images in one: side by side (left eye on the left) or one above
// the other (left eye on top), each in its half.
RgbImage packEyes(const RgbImage& left, const RgbImage& right, bool top_bottom) {
  RgbImage out(top_bottom ? left.width : left.width + right.width,
               top_bottom ? left.height + right.height : left.height);
  blit(left, out, 0, 0);
  blit(right, out, top_bottom ? 0 : left.width, top_bottom ? left.height : 0);
  return out;
}

// The agreed camera is shared between ranks as bytes (FrameSync::share).
static_assert(std::is_trivially_copyable_v<proto::CameraMsg>);

bool sameHead(const std::optional<HeadPose>& a, const std::optional<HeadPose>& b) {
  if (!a || !b) return a.has_value() == b.has_value();
  return a->position == b->position && a->orientation == b->orientation;
}

}  // namespace

int runTileServer(const TileServerOptions& opt, int rank, int size) {
  const WallConfig wall = loadWallConfig(opt.wall_path);
  if (opt.stall_ms > 0.0 && opt.stall_rank >= size) {
    if (rank == 0) {
      std::fprintf(stderr, "tessera-server: --inject-stall-rank %d: valid ranks are 0..%d\n", opt.stall_rank, size - 1);
    }
    return 1;
  }
  if (size != wall.tileCount()) {
    if (rank == 0) {
      std::fprintf(stderr,
                   "tessera-server: %s has %d tiles but %d MPI rank%s started; run `mpiexec -n %d "
                   "tessera-server ...`. (If you did start %d, your mpirun belongs to another MPI than "
                   "the one tessera-server was built with: use mpiexec.mpich.)\n",
                   opt.wall_path.c_str(), wall.tileCount(), size, size == 1 ? " was" : "s were", wall.tileCount(),
                   wall.tileCount());
    }
    return 1;
  }
  TileSceneOptions scene_options = opt.scene;
  // A frame-rate target caps the frame rate too, unless --max-fps does, and
  // allows each frame's work nine tenths of its time (the rest is the
  // readback, the barrier and the swap).
  const double cap_fps = opt.max_fps > 0.0 ? opt.max_fps : opt.target_fps;
  const double target_work_ms = opt.target_fps > 0.0 ? 0.9 * 1000.0 / opt.target_fps : 0.0;
  if (scene_options.renderer == TileRenderer::kEmbree) {
    resolveRenderThreads(opt.render_threads, rank, scene_options.quiet, scene_options);
  }
  const TileConfig& tile = wall.tiles[rank];
  const int width = wall.tile_width_px, height = wall.tile_height_px;

  DisplayMode mode = tile.display.mode;
  if (opt.display == "headless") mode = DisplayMode::kHeadless;
  if (opt.display == "window") mode = DisplayMode::kWindow;
  std::unique_ptr<Platform> platform;
  if (mode == DisplayMode::kWindow) {
    WindowOptions w;
    w.title = "Tessera tile " + std::to_string(rank) + " (" + wall.tileLabel(rank) + ")";
    w.monitor = tile.display.monitor;
    w.x = tile.display.position_px[0];
    w.y = tile.display.position_px[1];
    w.fullscreen = tile.display.fullscreen;
    w.stereo = tile.stereo_layout == StereoLayout::kQuadBuffer;
    platform = makeWindowPlatform(w);
    if (!platform) std::fprintf(stderr, "[tile %d] this build has no window support (TESSERA_WITH_GLFW=OFF)\n", rank);
  } else if (scene_options.renderer == TileRenderer::kEmbree) {
    platform = makeNoContextPlatform();  // the tracer's image is in memory: no EGL needed
  } else {
    platform = makeHeadlessPlatform();
  }
  std::string error;
  std::unique_ptr<TileScene> scene = chooseTileSceneKind(scene_options).make(scene_options, rank);
  bool ok = platform != nullptr;
  if (ok && !platform->init(width, height, error)) {
    std::fprintf(stderr, "[tile %d] %s platform: %s\n", rank, platform->name(), error.c_str());
    ok = false;
  }
  // A tile that shows both eyes draws each at the size its layout gives it;
  // a quad-buffered one without quad buffers (headless, or a display that
  // has none) packs them side by side instead.
  StereoLayout layout = tile.stereo_layout;
  if (ok && layout == StereoLayout::kQuadBuffer && !platform->quadBuffered()) {
    std::fprintf(stderr, "[tile %d] %s: no quad-buffered stereo; the eyes are packed side by side instead%s\n", rank,
                 mode == DisplayMode::kWindow ? "the display offers no stereo visual" : "headless",
                 wallHasFinalPasses(wall) ? ", without a final pass" : "");
    layout = StereoLayout::kSideBySide;
  }
  // A pass made for the whole tile does not fit two packed eyes: a
  // quad-buffered tile packing them has none (the parser refuses passes on
  // packed layouts; every rank still captures alike, with a plain copy).
  const bool packed_fallback = tile.stereo_layout == StereoLayout::kQuadBuffer && layout == StereoLayout::kSideBySide;
  const int eye_width = layout == StereoLayout::kSideBySide ? width / 2 : width;
  const int eye_height = layout == StereoLayout::kTopBottom ? height / 2 : height;
  if (ok && !scene->init(eye_width, eye_height, error)) {
    std::fprintf(stderr, "[tile %d] %s\n", rank, error.c_str());
    ok = false;
  }
  // What the projector shows: the same decision on every rank (captures of
  // projected tiles are collective), from the wall file alone.
  const bool final_passes = wallHasFinalPasses(wall);
  FinalPass final_pass;
  if (ok && final_passes && !packed_fallback && !final_pass.init(wall, rank, error)) {
    std::fprintf(stderr, "[tile %d] final pass: %s\n", rank, error.c_str());
    ok = false;
  }
  if (ok && final_pass.active() && !opt.scene.quiet) {
    std::fprintf(stderr, "[tile %d] final pass: %s\n", rank, final_pass.description().c_str());
  }
  // Shown as an image (not the scene's own framebuffer): a final pass's, or
  // both eyes'.
  const bool show_projected =
      (final_pass.active() || layout != StereoLayout::kNone) && platform && platform->showsFrames();
  auth::SharedSecret secret;
  if (ok && !opt.secret_path.empty() && !secret.load(opt.secret_path, error)) {
    std::fprintf(stderr, "[tile %d] --secret %s\n", rank, error.c_str());
    ok = false;
  }
  ImagePresenter projected_presenter;
  if (ok && rank == 0 && !opt.scene.quiet) {
    std::fprintf(stderr, "%s", scene->choices().c_str());
    if (opt.target_fps > 0.0) {
      if (scene->refines()) {
        std::fprintf(stderr,
                     "frame-rate target %g fps: each moving frame's LOD threshold from the slowest tile's last "
                     "frame (%.0f ms allowed), starting at %g px; capped at %g fps\n",
                     opt.target_fps, target_work_ms, opt.scene.dataset.threshold_px, cap_fps);
      } else {
        std::fprintf(stderr, "frame-rate target %g fps: a scene in memory has no levels of detail; capped only\n",
                     opt.target_fps);
      }
    }
  }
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
  ClientLink link(opt.client_host, opt.client_port, hello, secret.loaded() ? &secret : nullptr);
  if (rank == 0) {
    const proto::SceneBounds bounds = proto::sceneBoundsMessage(scene->bounds(), scene->triangleCount());
    if (bounds.triangles == 0 && scene->triangleCount() > 0) {
      std::fprintf(stderr,
                   "[tile 0] the scene's bounds reach beyond +-%g m: the client is told none, and a view "
                   "it fits looks at the origin\n",
                   proto::kMaxBoundsM);
    }
    if (!opt.scene.quiet) {
      std::fprintf(stderr, "[tile 0] scene bounds [%.9g, %.9g, %.9g] .. [%.9g, %.9g, %.9g] m; thumbnails 1/%d%s\n",
                   bounds.min.x, bounds.min.y, bounds.min.z, bounds.max.x, bounds.max.y, bounds.max.z, thumb_factor,
                   opt.thumb_factor > 0 ? "" : " (auto: they fill the mosaic view)");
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
  RgbImage pending_projected;  // what the projector shows of the pending frame, on a wall with final passes
  RgbImage pending_right;      // a quad-buffered tile's right eye (pending_projected its left)
  RgbImage pending_eyes;       // a tile that shows both eyes: its pending frame's picture
  double barrier_sum_ms = 0.0;
  std::uint64_t cameras_shared = 0;  // agreed cameras this rank lacked and got from another rank
  // Refinement while the camera rests (seeds/002 sec. 4): every decision
  // below comes from reduced values, so every rank draws the same frames.
  CameraPace pace;
  const bool refine_at_rest = opt.refine_at_rest && scene->refines();
  // A frame-rate target chooses each moving frame's LOD threshold from the
  // wall's last work time.
  std::optional<FrameRateTarget> target;
  if (opt.target_fps > 0.0 && scene->refines()) {
    target.emplace(target_work_ms, opt.scene.dataset.threshold_px, kTargetMinPx, kTargetMaxPx);
  }
  double work_ms = 0.0;        // this rank's work on its last frame
  bool pending_rest = false;   // the pending frame was drawn at rest
  bool settled = true;         // this rank's last frame: drawing it again would change nothing
  bool exact = false;          // this rank's last frame was exact
  bool wall_settled = true;    // every rank's last frame was settled: no rest frame is wanted
  bool capture_exact = false;  // the resting camera was captured: capture its exact image too
  auto frame_start = Clock::now();
  auto last_swap = frame_start;
  for (;;) {
    const LinkState st = link.state();
    const bool close_requested = platform->pollCloseRequested();
    SyncInput in{st.session, st.latest_seq, st.quit || close_requested, kNoCapture};
    if (!opt.capture_dir.empty()) {
      in.capture_seq = link.firstCaptureAfter(st.session, st.session == drawn_session ? drawn_seq : 0);
    }
    in.rest = refine_at_rest && frame > 0 && !have_pending && st.session == drawn_session &&
              st.latest_seq == drawn_seq && msSince(last_swap) >= pace.restAfterMs();
    in.settled = settled;
    in.exact = exact;
    in.work_ms = work_ms;
    const SyncResult agreed = sync.exchange(in);
    if (agreed.timed_out) exitOnPeerTimeout(rank, "the frame collective did not complete", opt.peer_timeout_s);

    if (have_pending) {  // frame N: past the barrier, swap and report
      if (layout == StereoLayout::kQuadBuffer) {
        projected_presenter.presentStereo(*platform, pending_projected, pending_right, rank);
      } else if (show_projected) {
        projected_presenter.present(*platform, pending_projected, rank);
      } else {
        scene->present(*platform);
      }
      last_swap = Clock::now();
      pending.barrier_ms = static_cast<float>(agreed.wait_ms);
      pending.frame_ms = static_cast<float>(msSince(frame_start));
      barrier_sum_ms += agreed.wait_ms;
      link.sendStats(pending, drawn_session);
      have_pending = false;
      wall_settled = agreed.settled;
      if (target && !pending_rest) target->frameDone(agreed.work_ms);
      if (pending_rest && agreed.exact && capture_exact) {
        // A tile that shows both eyes keeps its frame's picture: the scene
        // holds only the right eye's.
        const RgbImage exact_pixels = layout != StereoLayout::kNone ? pending_eyes : scene->readback();
        const RgbImage exact_projected = final_passes ? final_pass.apply(exact_pixels) : RgbImage();
        captureWall(opt.capture_dir, wall, rank, drawn_seq, exact_pixels, "_exact",
                    final_passes ? &exact_projected : nullptr, wall.blend.gamma);
        capture_exact = false;
      }
    }
    if (agreed.quit) break;
    const bool is_new = agreed.ready && (agreed.session != drawn_session || agreed.seq != drawn_seq);
    // A rest frame draws the last camera again, finer, while the wall rests
    // and some tile is not settled; a newer camera on any rank ends the rest.
    bool at_rest = !is_new && agreed.rest && !wall_settled;
    if (!is_new && !at_rest) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }

    // Frame N+1.
    frame_start = Clock::now();
    const double cpu_start_ms = processCpuMs();
    proto::CameraMsg cam = drawn;
    if (is_new) {
      const bool have_camera = link.camera(agreed.session, agreed.seq, cam);
      const FrameSync::ShareResult shared = sync.share(have_camera, &cam, static_cast<int>(sizeof cam));
      if (shared.timed_out) exitOnPeerTimeout(rank, "the other ranks did not share the camera", opt.peer_timeout_s);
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
      // A new camera where the last one was is a rest too (a client that
      // keeps sending a camera that does not move).
      at_rest = refine_at_rest && frame > 0 && sameCamera(cam.camera, drawn.camera) && sameHead(cam.head, drawn.head);
      if (!at_rest && frame > 0) pace.movingFrameStarted(msSince(last_swap) - msSince(frame_start));
    }
    // Decided from reduced values only, so every rank enters capture() alike.
    const bool want_capture = is_new && !opt.capture_dir.empty() && agreed.capture_seq <= agreed.seq;
    if (is_new && !at_rest) capture_exact = want_capture;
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
    if (cap_fps > 0.0) slack_ms = std::max(0.0, 0.9 * (1000.0 / cap_fps - msSince(frame_start)));
    FrameRest rest;
    if (at_rest) {
      pending.refine = proto::kRefineRest;
      rest.rest = true;
      rest.moved = [&link, session = agreed.session, seq = agreed.seq] {
        const LinkState now = link.state();
        return now.quit || now.session != session || now.latest_seq != seq;
      };
    }
    const double error_px = target && !at_rest ? target->thresholdPx() : 0.0;
    // The eye this tile shows of the viewer (tracked, or one of a stereo
    // pair); a tile with a stereo layout draws the left eye, then the right.
    const HeadPose* head = cam.head ? &*cam.head : nullptr;
    const bool both_eyes = layout != StereoLayout::kNone;
    FrameRest right_rest = rest;
    const Camera eye = eyeCamera(wall, cam.camera, head, both_eyes ? Eye::kLeft : wall.tiles[rank].eye);
    scene->draw(TileFrame{wall, eye, rank, shown_s, slack_ms, std::move(rest), error_px}, pending);
    auto t_read = Clock::now();
    scene->finish(pending);
    RgbImage left_eye, right_eye;
    bool left_settled = true;
    if (both_eyes) {
      left_eye = scene->readback();
      left_settled = scene->settled();
      proto::FrameStats right_stats;
      const Camera right = eyeCamera(wall, cam.camera, head, Eye::kRight);
      scene->draw(TileFrame{wall, right, rank, shown_s, slack_ms, std::move(right_rest), error_px}, right_stats);
      t_read = Clock::now();
      scene->finish(right_stats);
      right_eye = scene->readback();
      addEyeStats(pending, right_stats);
    }
    // What the frame-rate target weighs: the drawing, not the waits for
    // geometry (which only the time a cap leaves pays for).
    work_ms = std::max(0.0, msSince(frame_start) - pending.fetch_wait_ms);
    settled = scene->settled() && left_settled;
    exact = (pending.refine & proto::kRefineExact) != 0;
    pending_rest = at_rest;
    if (stalled) pending.draw_ms += static_cast<float>(opt.stall_ms);
    const bool want_thumb = link.thumbnailWanted();
    RgbImage pixels;
    if (layout == StereoLayout::kQuadBuffer) {
      pixels = left_eye;  // thumbnails and captures: the left eye
    } else if (both_eyes) {
      pixels = packEyes(left_eye, right_eye, layout == StereoLayout::kTopBottom);
    } else if (want_thumb || want_capture || show_projected) {
      pixels = scene->readback();
    }
    if (layout == StereoLayout::kQuadBuffer && show_projected) {
      pending_projected = final_pass.apply(left_eye);
      pending_right = final_pass.apply(right_eye);
    } else if (show_projected || (want_capture && final_passes)) {
      pending_projected = final_pass.apply(pixels);
    }
    const double readback_ms = msSince(t_read);
    if (want_capture) {
      captureWall(opt.capture_dir, wall, rank, agreed.seq, pixels, "", final_passes ? &pending_projected : nullptr,
                  wall.blend.gamma);
    }
    if (both_eyes && refine_at_rest) pending_eyes = pixels;  // for an exact capture after the barrier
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

    if (cap_fps > 0.0) {
      const double budget_ms = 1000.0 / cap_fps;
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
    std::fprintf(stderr,
                 "[tile %d] exiting after %llu frames, mean barrier wait %.3f ms, thumbnails sent %llu, "
                 "dropped %llu, cameras taken from another rank %llu, peak resident memory %.1f MiB\n",
                 rank, static_cast<unsigned long long>(frame), frame ? barrier_sum_ms / frame : 0.0,
                 static_cast<unsigned long long>(link.thumbnailsSent()),
                 static_cast<unsigned long long>(link.thumbnailsDropped()),
                 static_cast<unsigned long long>(cameras_shared), static_cast<double>(ru.ru_maxrss) / 1024.0);
  }
  return 0;
}

}  // namespace tessera
