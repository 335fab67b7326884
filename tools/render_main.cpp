// tessera-render: the reference renderer. One process draws the whole wall at
// full resolution (or a single tile) of the same scene with the same renderer
// as the tile servers (OpenGL, or the ray tracer), into an image file: the
// other side of the stitching test (invariant 1). With --dataset it draws a
// dataset at its finest level or, with --lod-error-px, at the levels of
// detail the tile servers choose, rasterized or ray-traced: the out-of-core
// tests' references. Cost: one scene load and one frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/camera.h"
#include "common/camera_fit.h"
#include "common/camera_path.h"
#include "common/clock.h"
#include "common/color_map.h"
#include "common/head_path.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "image_io/image_io.h"
#include "input/mesh_reader.h"
#include "input/scene_source.h"
#include "raytrace/level_scene.h"
#include "raytrace/mesh_tracer.h"
#include "raytrace/node_tracer.h"
#include "raytrace/trace_device.h"
#include "render/back_faces.h"
#include "render/node_renderer.h"
#include "render/platform.h"
#include "render/point_renderer.h"
#include "render/scene_renderer.h"
#include "selection/selection_view.h"
#include "selection/selector.h"

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;

// "x,y,z" -> vector; nullopt unless exactly three finite numbers.
std::optional<glm::dvec3> parseVec3(const std::string& text) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      if (item.find_first_not_of(" \t", used) != std::string::npos || !std::isfinite(v)) {
        return std::nullopt;
      }
      values.push_back(v);
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  if (values.size() != 3) return std::nullopt;
  return glm::dvec3(values[0], values[1], values[2]);
}

const CLI::Validator kVec3Validator(
    [](std::string& text) -> std::string {
      return parseVec3(text) ? std::string() : "expected three comma-separated numbers x,y,z, got '" + text + "'";
    },
    "X,Y,Z");

struct Options {
  std::string wall_path;
  SceneSource scene;
  std::string path_file;
  std::optional<int> frame;
  double rate_hz = 30.0;
  std::optional<double> time_s;
  std::string eye, target, up = "0,0,1";
  double fov_deg = kFitFovYDeg;
  std::optional<double> near_m, far_m;  // unset: fitDepthRange() of the scene's bounds
  std::string write_path;
  std::optional<int> tile;
  std::string output;
  std::uint32_t chunk_triangles = 65536;
  int repeat = 1;
  std::string dataset_dir;
  std::uint64_t arena_mib = 512;
  std::optional<double> lod_error_px;
  bool skip_bad = false;
  std::string back_faces = "auto";
  std::string renderer = "gl";
  int render_threads = 0;
  std::string head, head_path;  // a tracked head: one pose, or a head path sampled at the frame's time
  std::string stereo_eye;       // left, right, both; unset: --tile's own eye, else both
  std::string tile_pixels;      // with --tile: draw its view at W,H instead of the tile's size
  PointStyleOptions points;     // a point dataset's splats
};

// Draws one image as a tile server shows it once it has measured the view:
// `draw_frame` draws and finishes one frame, and kAuto draws a second one
// when the first one's probe found back faces. Returns that first frame's
// measurement.
template <typename Renderer, typename DrawFrame>
BackFaceFrame drawMeasured(Renderer& renderer, BackFaces mode, DrawFrame&& draw_frame) {
  renderer.setBackFaces(mode);
  draw_frame();
  const BackFaceFrame first = renderer.backFaces();
  if (first.found) draw_frame();
  return first;
}

// A ray tracer under the tile servers' back-face rule (WholeTileBackFaces),
// with the calls drawMeasured() makes of a GL renderer: `trace(cull)` traces
// the whole image with back faces culled or drawn.
struct TracedRenderer {
  TracedRenderer(std::function<TraceStats(bool cull)> trace_image, int width, int height)
      : trace(std::move(trace_image)), pixels(static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height)) {}

  std::function<TraceStats(bool cull)> trace;
  std::uint64_t pixels;
  WholeTileBackFaces rule;
  BackFaceFrame last;
  TraceStats stats;  // the last frame's image; frame_ms summed over the frame's traces

  void setBackFaces(BackFaces mode) { rule.set(mode, pixels); }
  BackFaceFrame backFaces() const { return last; }
  void draw() {
    double frame_ms = 0.0;
    last = rule.drawFrame([&](bool cull) {
      stats = trace(cull);
      frame_ms += stats.frame_ms;
      return stats.back_face_pixels;
    });
    stats.frame_ms = frame_ms;
  }
};

// What an image's back faces came to, for the report line.
std::string backFacesText(BackFaces mode, const BackFaceFrame& f) {
  if (mode != BackFaces::kAuto) return std::string("back faces ") + (mode == BackFaces::kCull ? "culled" : "drawn");
  return std::string("back faces ") + (f.found ? "drawn" : "culled") + " (nearest in " + std::to_string(f.pixels) +
         " pixels)";
}

struct DatasetFrame {
  std::uint64_t triangles = 0;
  std::uint64_t finest_triangles = 0;  // of the leaves in the frustum at level 0 (LOD mode: for comparison)
  std::uint32_t levels_drawn = 0, levels_wanted = 0, inner_levels = 0, leaves_total = 0, passes = 0;
  std::uint32_t skipped_bad = 0;
  std::uint64_t bytes_read = 0;
  std::uint64_t points_as_pixels = 0;  // a point dataset's splats under a pixel, drawn as one-pixel GL points
  std::uint64_t splats_computed = 0;   // a point dataset's splats through the compute pass
  double draw_ms = 0.0;                // a point dataset: drawing alone (each pass's draw to glFinish)
};

// The leaves at level 0 that may intersect the frustum, nearest first: the
// "finest level, draw everything" reference of the out-of-core path.
std::vector<NodeKey> finestLeaves(const dataset::Hierarchy& h, const Camera& camera, const Frustum& frustum,
                                  DatasetFrame& frame) {
  const BoxPlaneCuller culler(camera, frustum);
  std::vector<std::pair<double, std::uint32_t>> leaves;
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    const dataset::NodeRecord& n = h.nodes[i];
    if (n.child_count != 0 || n.level_count == 0) continue;
    ++frame.leaves_total;
    const glm::dvec3 center_cam = culler.toCamera(n.box.center());
    if (culler.mayBeVisible(center_cam, n.box.size() * 0.5)) {
      leaves.push_back({glm::dot(center_cam, center_cam), i});
    }
  }
  std::sort(leaves.begin(), leaves.end());
  std::vector<NodeKey> keys;
  keys.reserve(leaves.size());
  for (const auto& [distance2, node] : leaves) {
    keys.push_back({node, 0});
    frame.finest_triangles += h.nodes[node].levels[0].triangle_count;
  }
  return keys;
}

// The node levels a tile server draws with "--lod on --error-px PX
// --visibility frustum" once everything it wants is resident: the selector
// (selection/) with frustum culling against `frustum`, the level of
// detail from the whole wall's pixel density, no visibility estimate, in the
// selector's order. So tiles drawn by the servers and this whole-wall image
// make the same level-of-detail choice for every node (invariant 1).
std::vector<NodeKey> lodLevels(const dataset::Hierarchy& h, const WallConfig& wall, const Camera& camera,
                               const Frustum& frustum, double threshold_px, DatasetFrame& frame) {
  selection::SelectionView view;
  view.camera = camera;
  view.frustum = frustum;
  view.pixels_per_radian = selection::wallPixelsPerRadian(wall, camera);
  selection::SelectionSettings settings;
  settings.visibility = selection::VisibilityMode::kAll;
  settings.lod = true;
  settings.threshold_px = threshold_px;
  selection::Selector selector(h);
  selector.begin(view, settings);
  std::vector<NodeKey> keys;
  keys.reserve(selector.draws().size());
  for (const selection::DrawItem& d : selector.draws()) {
    keys.push_back({d.node, static_cast<std::uint32_t>(d.level)});
    if (h.nodes[d.node].child_count != 0) ++frame.inner_levels;
  }
  DatasetFrame finest;
  finestLeaves(h, camera, frustum, finest);
  frame.finest_triangles = finest.finest_triangles;
  frame.leaves_total = finest.leaves_total;
  return keys;
}

// Draws `keys` in order through the tile servers' NodeRenderer. Levels go to
// the arena in passes when they do not fit at once (the depth buffer carries
// over), so any dataset draws with a bounded arena. A payload that fails to
// load throws InputError naming the file and offset, or with `skip_bad` is
// reported on stderr and left out: what a tile server draws when it marks a
// level bad and has nothing coarser resident.
void drawDatasetLevels(const dataset::DatasetReader& reader, NodeRenderer& renderer, const Camera& camera,
                       const Frustum& frustum, const std::vector<NodeKey>& keys, bool skip_bad, DatasetFrame& frame) {
  const dataset::Hierarchy& h = reader.hierarchy();
  frame.levels_wanted = static_cast<std::uint32_t>(keys.size());
  renderer.releaseAll();
  renderer.beginFrame(camera, frustum);
  std::vector<NodeKey> pass;
  std::string error;
  std::size_t next = 0;
  bool first_pass = true;
  while (first_pass || next < keys.size()) {
    first_pass = false;
    pass.clear();
    while (next < keys.size()) {
      const NodeKey key = keys[next];
      auto geometry = std::make_shared<dataset::NodeGeometry>();
      if (!reader.loadLevel(key.node, key.level, *geometry, error)) {
        if (!skip_bad) throw InputError(error);
        std::fprintf(stderr, "tessera-render: left out: %s\n", error.c_str());
        ++frame.skipped_bad;
        ++next;
        continue;
      }
      const UploadResult result = renderer.upload(key, h.nodes[key.node].origin, geometry);
      if (result == UploadResult::kNoSpace && !pass.empty()) break;  // draw this pass, then retry
      if (result == UploadResult::kNoSpace || result == UploadResult::kTooLarge) {
        throw InputError(reader.dir() + ": node " + std::to_string(key.node) + " level " + std::to_string(key.level) +
                         " (" + std::to_string(geometry->vertexCount()) + " vertices, " +
                         std::to_string(geometry->triangleCount()) + " triangles) does not fit the " +
                         std::to_string(renderer.arenaBytes()) + "-byte arena; raise --arena-mib");
      }
      frame.bytes_read += h.nodes[key.node].levels[key.level].length;
      if (result == UploadResult::kQueued) pass.push_back(key);
      ++next;
    }
    renderer.pumpUploads(0);
    const NodeDrawStats stats = renderer.draw(pass);
    frame.triangles += stats.triangles;
    frame.levels_drawn += stats.levels_drawn;
    ++frame.passes;
    if (next < keys.size()) {
      renderer.endPass();  // the arena is rewritten next; let this pass rasterize first
      renderer.releaseAll();
    }
  }
}

// Draws `keys` of a point dataset, in passes when they do not fit the GPU
// budget at once (the depth buffer carries over; additive splats add up
// across passes alike; blended splats go back to front over all passes, as
// a tile server orders them). Bad payloads as drawDatasetLevels().
void drawPointLevels(const dataset::DatasetReader& reader, PointRenderer& renderer, const Camera& camera,
                     const Frustum& frustum, std::vector<NodeKey> keys, bool skip_bad, DatasetFrame& frame) {
  const dataset::Hierarchy& h = reader.hierarchy();
  if (renderer.style().mode == SplatMode::kBlended) orderBackToFront(h, camera.position, keys);
  frame.levels_wanted = static_cast<std::uint32_t>(keys.size());
  renderer.releaseAll();
  renderer.beginFrame(camera, frustum);
  std::vector<NodeKey> pass;
  std::string error;
  std::size_t next = 0;
  bool first_pass = true;
  while (first_pass || next < keys.size()) {
    first_pass = false;
    pass.clear();
    while (next < keys.size()) {
      const NodeKey key = keys[next];
      dataset::NodePoints points;
      if (!reader.loadPointLevel(key.node, key.level, points, error)) {
        if (!skip_bad) throw InputError(error);
        std::fprintf(stderr, "tessera-render: left out: %s\n", error.c_str());
        ++frame.skipped_bad;
        ++next;
        continue;
      }
      const std::uint64_t bytes = PointRenderer::levelBytes(points.size());
      if (bytes > renderer.budgetBytes()) {
        throw InputError(reader.dir() + ": node " + std::to_string(key.node) + " level " + std::to_string(key.level) +
                         " (" + std::to_string(points.size()) + " points) does not fit the " +
                         std::to_string(renderer.budgetBytes()) + "-byte arena; raise --arena-mib");
      }
      if (renderer.residentBytes() + bytes > renderer.budgetBytes() && !pass.empty()) break;  // draw this pass first
      renderer.upload(key, h.nodes[key.node].origin, points);
      frame.bytes_read += h.nodes[key.node].levels[key.level].length;
      pass.push_back(key);
      ++next;
    }
    // Timed to glFinish, so that the draw's time is not hidden in the next
    // pass's reads (the GL queues the draw and returns).
    const auto draw_start = std::chrono::steady_clock::now();
    const PointDrawStats stats = renderer.draw(pass);
    renderer.waitForDrawing();
    frame.draw_ms += msSince(draw_start);
    frame.triangles += stats.points;
    frame.points_as_pixels += stats.points_as_pixels;
    frame.splats_computed += stats.splats_computed;
    frame.levels_drawn += stats.levels_drawn;
    ++frame.passes;
    if (next < keys.size()) renderer.releaseAll();
  }
}

// The scenes of `keys` as a ray-traced tile server's fetch threads build
// them (LevelScene, one per level), all at once (a traced frame needs no
// passes), and the levels to trace: each scene at its node's origin. Bad
// payloads as drawDatasetLevels(); a level Embree refuses throws.
std::vector<std::shared_ptr<const LevelScene>> buildLevelScenes(const dataset::DatasetReader& reader,
                                                                const std::shared_ptr<TraceDevice>& device,
                                                                const std::vector<NodeKey>& keys, bool skip_bad,
                                                                std::vector<TracedLevel>& levels, DatasetFrame& frame) {
  const dataset::Hierarchy& h = reader.hierarchy();
  frame.levels_wanted = static_cast<std::uint32_t>(keys.size());
  std::vector<std::shared_ptr<const LevelScene>> scenes;
  scenes.reserve(keys.size());
  std::string error;
  for (const NodeKey key : keys) {
    dataset::NodeGeometry geometry;
    if (!reader.loadLevel(key.node, key.level, geometry, error)) {
      if (!skip_bad) throw InputError(error);
      std::fprintf(stderr, "tessera-render: left out: %s\n", error.c_str());
      ++frame.skipped_bad;
      continue;
    }
    std::shared_ptr<const LevelScene> scene = LevelScene::build(device, geometry, error);
    if (!scene) {
      throw InputError(reader.dir() + ": node " + std::to_string(key.node) + " level " + std::to_string(key.level) +
                       ": ray tracer: " + error);
    }
    frame.bytes_read += h.nodes[key.node].levels[key.level].length;
    frame.triangles += scene->triangleCount();
    ++frame.levels_drawn;
    levels.push_back({scene.get(), h.nodes[key.node].origin});
    scenes.push_back(std::move(scene));
  }
  frame.passes = 1;
  return scenes;
}

int run(int argc, char** argv) {
  Options opt;
  CLI::App
      app("tessera-render: the reference renderer. Draws one frame of a scene with the tile servers'\n"
          "renderer (--renderer gl: OpenGL, headless EGL; embree: ray-traced on the CPU) into an\n"
          "image file: the whole wall at full resolution (bezels included, the pixels a bezel hides\n"
          "are drawn too), or with --tile N only that tile.\n"
          "The camera comes from a camera path (--path, at --frame K of a --rate HZ playback, or at\n"
          "--time T seconds), from --eye/--target/--up/--fov, or, given neither, is the view that fits\n"
          "the whole scene (common/camera_fit.h: its bounding sphere in the whole wall's view, from\n"
          "20 degrees above), the first camera of the scene's generated orbit. Frame K of a path is\n"
          "the camera at t0 + K / rate, exactly as tessera-client samples it, so the image can be\n"
          "compared with the wall's own capture of that frame. The depth range follows the scene's\n"
          "size unless --near and --far say otherwise, as in tessera-client.\n\n"
          "With --write-path FILE it writes the scene's generated orbit for the wall (the camera path\n"
          "tessera-client --orbit plays: a full turn in 24 s about the fitted view) and, without\n"
          "--output, exits without drawing (and without needing EGL):\n"
          "  tessera-render --wall config/wall_2x2.json --mesh bunny.obj --write-path bunny.path\n\n"
          "With --dataset DIR it draws a dataset (tessera-build) instead: every leaf at level 0 through\n"
          "the tile servers' node renderer (or, with --renderer embree, their node tracer, one BVH a\n"
          "level as their fetch threads build it), the out-of-core path's \"finest level\" reference. With\n"
          "--lod-error-px PX as well it draws the levels of detail the tile servers choose with\n"
          "--lod on --error-px PX --visibility frustum (chosen from the whole wall's pixel density, so\n"
          "the same for every tile), everything resident: the reference with levels of detail.\n\n"
          "Options may also come from a TOML file, --config FILE, as tessera-server's (e.g. a point\n"
          "cloud's look, config/points/): what the command line gives overrides it.\n"
          "Vectors are X,Y,Z; one that starts with a minus sign needs '=': --eye=-80,-60,25.\n"
          "Errors (bad wall file, path, mesh, options, no EGL) print a message and exit with 1.\n\n"
          "Examples:\n"
          "  tessera-render --wall config/wall_2x2.json --path config/paths/plant_orbit.path\n"
          "                 --frame 30 --rate 30 --output whole.png\n"
          "  tessera-render --wall config/wall_2x2.json --eye=-80,-60,25 --target 0,0,5 --tile 1\n"
          "                 --output tile1.png\n"
          "  tessera-render --wall config/wall_2x2.json --dataset plant.tess --path config/paths/plant_orbit.path\n"
          "                 --frame 30 --output whole-dataset.png",
          "tessera-render");
  app.add_option("--wall", opt.wall_path, "wall configuration (JSON), e.g. config/wall_2x2.json")->required();
  addConfigOption(app);
  addSceneOptions(app, opt.scene);

  auto* path_opt = app.add_option("--path", opt.path_file, "camera path file (see common/camera_path.h)")
                       ->group("Camera from a path");
  auto* frame_opt = app.add_option("--frame", opt.frame, "frame K of the path played at --rate (default 0)")
                        ->check(CLI::NonNegativeNumber)
                        ->needs(path_opt)
                        ->group("Camera from a path");
  app.add_option("--rate", opt.rate_hz, "playback rate in Hz for --frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->needs(frame_opt)
      ->group("Camera from a path");
  app.add_option("--time", opt.time_s, "time on the path in seconds (clamped to the path)")
      ->needs(path_opt)
      ->excludes(frame_opt)
      ->group("Camera from a path");

  auto* eye_opt = app.add_option("--eye", opt.eye, "eye position in world metres")
                      ->check(kVec3Validator)
                      ->excludes(path_opt)
                      ->group("Camera by hand");
  auto* target_opt = app.add_option("--target", opt.target, "point looked at in world metres")
                         ->check(kVec3Validator)
                         ->needs(eye_opt)
                         ->excludes(path_opt)
                         ->group("Camera by hand");
  eye_opt->needs(target_opt);
  app.add_option("--up", opt.up, "up direction (not parallel to the view direction)")
      ->capture_default_str()
      ->check(kVec3Validator)
      ->needs(eye_opt)
      ->group("Camera by hand");
  app.add_option("--fov", opt.fov_deg,
                 "vertical field of view of the whole wall in degrees (by hand, and of the fitted view and\n"
                 "the orbit)")
      ->capture_default_str()
      ->check(CLI::Range(1e-3, 179.999))
      ->excludes(path_opt)
      ->group("Camera by hand");
  app.add_option("--write-path", opt.write_path,
                 "write the scene's generated orbit for this wall to FILE (a camera path; without --output,\n"
                 "nothing is drawn)")
      ->excludes(path_opt)
      ->excludes(eye_opt);

  app.add_option("--near", opt.near_m, "near plane distance in metres (default: 1e-4 of the scene's bounding radius)")
      ->check(CLI::PositiveNumber);
  app.add_option("--far", opt.far_m, "far plane distance in metres (default: 1000 times the scene's bounding radius)")
      ->check(CLI::PositiveNumber);
  app.add_option("--tile", opt.tile, "render only tile N (its rank) at the tile's size")->check(CLI::NonNegativeNumber);
  auto* head_opt = app.add_option("--head", opt.head,
                                  "a tracked viewer's head, x,y,z[,qw,qx,qy,qz] in the wall file's frame (metres):\n"
                                  "every frustum is seen from it, as tessera-client --head-path makes the tiles do");
  app.add_option("--head-path", opt.head_path,
                 "a head path (common/head_path.h), sampled at the frame's time (--path's, else --time or\n"
                 "--frame / --rate)")
      ->check(CLI::ExistingFile)
      ->excludes(head_opt);
  app.add_option("--stereo-eye", opt.stereo_eye,
                 "draw this eye of the viewer: left, right or both (default: --tile's own eye, else both;\n"
                 "the eyes are wall.stereo.eye_separation_m apart)")
      ->check(CLI::IsMember({"left", "right", "both"}));
  app.add_option("--tile-pixels", opt.tile_pixels,
                 "with --tile: draw the tile's view at W,H pixels instead of its size (one eye of a tile whose\n"
                 "stereo_layout packs both: half its width or height)")
      ->type_name("W,H");
  app.add_option("--chunk-triangles", opt.chunk_triangles,
                 "triangles per culling chunk (as tessera-server's option of that name)")
      ->capture_default_str()
      ->check(CLI::Range(1u, 1u << 24));
  app.add_option("--repeat", opt.repeat,
                 "draw the frame N times and report the last (the first includes shader compilation)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  auto* dataset_opt =
      app.add_option("--dataset", opt.dataset_dir,
                     "draw a dataset directory (tessera-build) instead of a scene: every leaf at level 0, the\n"
                     "out-of-core path's \"finest level, draw everything\" reference")
          ->check(CLI::ExistingDirectory)
          ->group("Dataset");
  app.add_option("--arena-mib", opt.arena_mib,
                 "GPU geometry arena for --dataset in MiB; leaves that do not fit go in further passes")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 16))
      ->needs(dataset_opt)
      ->group("Dataset");
  app.add_option("--lod-error-px", opt.lod_error_px,
                 "draw the levels of detail a tile server chooses for this screen-space error bound in\n"
                 "pixels (its --lod on --error-px), frustum culling only, instead of every leaf at level 0")
      ->check(CLI::Range(0.0, 1e6))
      ->needs(dataset_opt)
      ->group("Dataset");
  app.add_flag("--skip-bad-payloads", opt.skip_bad,
               "report a payload that fails to load (checksum, decode) on stderr and draw the frame\n"
               "without it, as a tile server does with nothing coarser resident (default: exit with 1)")
      ->needs(dataset_opt)
      ->group("Dataset");
  app.add_option("--splats", opt.points.splats,
                 "a point dataset's splats: opaque (depth-tested discs, oriented where the points have normals),\n"
                 "additive (cumulative blending of scattered data), blended (semi-transparent discs sorted\n"
                 "back to front) or auto (additive for scattered data, else opaque)")
      ->check(CLI::IsMember({"auto", "opaque", "additive", "blended"}))
      ->capture_default_str()
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--color-map", opt.points.color_map,
                 "a point dataset with a scalar: the colour map (viridis, inferno, coolwarm, grey)")
      ->capture_default_str()
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--scalar-range", opt.points.scalar_range,
                 "MIN,MAX of the scalar the colour map spans (default: the dataset's range)")
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--exposure", opt.points.exposure, "additive splats: the light one input point's splat adds")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str()
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--opacity", opt.points.opacity, "blended splats: the opacity of one input point's splat")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str()
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--splat-scale", opt.points.splat_scale, "every splat's radius times this")
      ->check(CLI::Range(1e-3, 1e3))
      ->capture_default_str()
      ->needs(dataset_opt)
      ->group("Points");
  app.add_option("--back-faces", opt.back_faces,
                 "as tessera-server's option (its --help says how auto measures): draw, cull, or auto, the\n"
                 "image a tile server shows once it has measured this view")
      ->check(CLI::IsMember({"auto", "cull", "draw"}))
      ->capture_default_str();
  app.add_option("--renderer", opt.renderer,
                 "as tessera-server's option: gl (OpenGL) or embree (ray-traced on the CPU, a scene or --dataset)")
      ->check(CLI::IsMember({"gl", "embree"}))
      ->capture_default_str();
  app.add_option("--render-threads", opt.render_threads,
                 "threads the ray tracer (--renderer embree) draws with; 0: one a core of this machine")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--output", opt.output, "image file to write (.png, .exr, ...); required unless --write-path");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (reportConfigError(app, e, "tessera-render")) return 1;
    return app.exit(e) == 0 ? 0 : 1;  // --help is not an error
  }

  if (opt.near_m && opt.far_m && !(*opt.far_m > *opt.near_m)) {
    std::fprintf(stderr, "tessera-render: --far (%g) must be greater than --near (%g)\n", *opt.far_m, *opt.near_m);
    return 1;
  }
  if (opt.output.empty() && opt.write_path.empty()) {
    std::fprintf(stderr,
                 "tessera-render: --output FILE is required (or --write-path FILE alone, to write the "
                 "scene's orbit without drawing)\n");
    return 1;
  }
  if (!opt.dataset_dir.empty() && !opt.scene.mesh_path.empty()) {
    std::fprintf(stderr, "tessera-render: --dataset and --mesh exclude each other; give one\n");
    return 1;
  }
  const bool traced = opt.renderer == "embree";
  const WallConfig wall = loadWallConfig(opt.wall_path);
  if (opt.tile && *opt.tile >= wall.tileCount()) {
    std::fprintf(stderr, "tessera-render: --tile %d does not exist in %s; valid 0..%d\n", *opt.tile,
                 opt.wall_path.c_str(), wall.tileCount() - 1);
    return 1;
  }
  const bool draw = !opt.output.empty();
  const BackFaces back_faces = *parseBackFaces(opt.back_faces);  // checked by CLI::IsMember
  int width = opt.tile ? wall.tile_width_px : wall.wallWidthPx();
  int height = opt.tile ? wall.tile_height_px : wall.wallHeightPx();
  if (!opt.tile_pixels.empty()) {
    int w = 0, h = 0;
    char tail = 0;
    if (!opt.tile || std::sscanf(opt.tile_pixels.c_str(), "%d,%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 ||
        w > 16384 || h > 16384) {
      std::fprintf(stderr, "tessera-render: --tile-pixels %s: expected W,H (1..16384 each), with --tile\n",
                   opt.tile_pixels.c_str());
      return 1;
    }
    width = w;
    height = h;
  }
  // The context first, so that a missing EGL fails before a long scene load
  // (the ray tracer needs none).
  std::unique_ptr<Platform> platform;
  std::string error;
  if (draw && !traced) {
    platform = makeHeadlessPlatform();
    if (!platform->init(width, height, error)) {
      std::fprintf(stderr, "tessera-render: %s platform: %s\n", platform->name(), error.c_str());
      return 1;
    }
  }

  // The scene, and the box of its triangles: what the tile servers report to
  // the client (a dataset's root box equals the mesh's it was built from).
  dataset::DatasetReader reader;
  std::optional<Mesh> mesh;
  std::string scene_text;
  double load_ms = 0.0;
  Box3 bounds;
  if (!opt.dataset_dir.empty()) {
    if (!reader.open(opt.dataset_dir, error)) {
      std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
      return 1;
    }
    bounds = dataset::viewBounds(reader.hierarchy());
    scene_text = "dataset " + opt.dataset_dir;
  } else {
    const auto load_start = std::chrono::steady_clock::now();
    mesh = loadScene(opt.scene, &scene_text);
    load_ms = msSince(load_start);
    bounds = triangleBounds(*mesh);
  }

  if (!opt.write_path.empty()) {
    const CameraPath orbit = orbitPath(bounds, wall, opt.fov_deg);
    if (!orbit.save(opt.write_path, error)) {
      std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
      return 1;
    }
    std::printf(
        "tessera-render: wrote the generated orbit of %s (bounds [%.9g, %.9g, %.9g] .. [%.9g, %.9g, %.9g] m) "
        "for %s: %zu keyframes over %g s -> %s\n",
        scene_text.c_str(), bounds.min.x, bounds.min.y, bounds.min.z, bounds.max.x, bounds.max.y, bounds.max.z,
        opt.wall_path.c_str(), orbit.keyframes().size(), orbit.durationS(), opt.write_path.c_str());
    if (!draw) return 0;
  }

  const DepthRange fitted_depth = fitDepthRange(bounds);
  const DepthRange depth{opt.near_m.value_or(fitted_depth.near_m), opt.far_m.value_or(fitted_depth.far_m)};
  if (!(depth.far_m > depth.near_m)) {
    std::fprintf(stderr,
                 "tessera-render: the far plane (%g m) must lie beyond the near plane (%g m); the one not "
                 "given comes from the scene's size: give both --near and --far\n",
                 depth.far_m, depth.near_m);
    return 1;
  }
  Camera camera;
  std::string camera_text;
  // The frame's time: a head path is sampled at it too (without a camera
  // path, --time or --frame / --rate).
  double frame_time_s = opt.time_s.value_or(opt.frame.value_or(0) / opt.rate_hz);
  if (!opt.path_file.empty()) {
    const CameraPath path = CameraPath::load(opt.path_file);
    // CameraPath::frameTime is how the client samples frame K too.
    const double t = opt.time_s ? *opt.time_s : path.frameTime(opt.frame.value_or(0), opt.rate_hz);
    frame_time_s = t;
    camera = path.sample(t, depth.near_m, depth.far_m);
    char buffer[96];
    if (opt.time_s) {
      std::snprintf(buffer, sizeof buffer, "t=%.6g s", t);
    } else {
      std::snprintf(buffer, sizeof buffer, "frame %d at %g Hz (t=%.6g s)", opt.frame.value_or(0), opt.rate_hz, t);
    }
    camera_text = opt.path_file + " " + buffer;
  } else if (!opt.eye.empty()) {
    const glm::dvec3 eye = *parseVec3(opt.eye), target = *parseVec3(opt.target), up = *parseVec3(opt.up);
    const glm::dvec3 view = target - eye;
    if (glm::length(view) == 0.0) {
      std::fprintf(stderr, "tessera-render: --eye and --target are the same point\n");
      return 1;
    }
    if (glm::length(glm::cross(glm::normalize(view), up)) < 1e-9) {
      std::fprintf(stderr, "tessera-render: --up (%s) is parallel to the view direction\n", opt.up.c_str());
      return 1;
    }
    camera = lookAt(eye, target, up, opt.fov_deg * kPi / 180.0);
    camera.near_m = depth.near_m;
    camera.far_m = depth.far_m;
    camera_text = "eye " + opt.eye + " target " + opt.target;
  } else {
    // The first camera of the orbit: the same numbers a written path holds.
    camera = orbitPath(bounds, wall, opt.fov_deg).sample(0.0, depth.near_m, depth.far_m);
    char buffer[160];
    std::snprintf(buffer, sizeof buffer, "the fitted view (eye %.9g,%.9g,%.9g)", camera.position.x, camera.position.y,
                  camera.position.z);
    camera_text = buffer;
  }

  // The eye drawn: a tracked head's, one of a stereo pair, as the tiles' (eyeCamera()).
  {
    std::optional<HeadPose> head;
    if (!opt.head.empty()) {
      std::string text = opt.head, why;
      std::replace(text.begin(), text.end(), ',', ' ');
      HeadPose pose;
      if (!parseHeadPose(text, pose, why)) {
        std::fprintf(stderr, "tessera-render: --head %s: %s\n", opt.head.c_str(), why.c_str());
        return 1;
      }
      head = pose;
    } else if (!opt.head_path.empty()) {
      head = HeadPath::load(opt.head_path).sample(frame_time_s);
    }
    Eye eye = opt.tile && *opt.tile < wall.tileCount() ? wall.tiles[*opt.tile].eye : Eye::kMono;
    if (!opt.stereo_eye.empty())
      eye = opt.stereo_eye == "left" ? Eye::kLeft : opt.stereo_eye == "right" ? Eye::kRight : Eye::kMono;
    camera = eyeCamera(wall, camera, head ? &*head : nullptr, eye);
    if (head || eye != Eye::kMono) {
      char buffer[160];
      std::snprintf(buffer, sizeof buffer, ", %s eye at %.4g,%.4g,%.4g m from the wall's centre",
                    eye == Eye::kLeft    ? "left"
                    : eye == Eye::kRight ? "right"
                                         : "the",
                    camera.eye_wall_m.x, camera.eye_wall_m.y, camera.eye_wall_m.z);
      camera_text += buffer;
    }
  }
  const Frustum frustum =
      opt.tile ? tileFrustum(wall, camera, *opt.tile) : pixelRectFrustum(wall, camera, 0, 0, width, height);
  const std::string what = opt.tile ? "tile " + std::to_string(*opt.tile) : std::string("whole wall");
  if (!opt.dataset_dir.empty()) {
    const dataset::Hierarchy& h = reader.hierarchy();
    const auto selectLevels = [&](DatasetFrame& frame) {
      return opt.lod_error_px ? lodLevels(h, wall, camera, frustum, *opt.lod_error_px, frame)
                              : finestLeaves(h, camera, frustum, frame);
    };
    DatasetFrame frame;
    double frame_ms = 0.0;
    BackFaceFrame back;
    RgbImage image;
    std::string frame_text;  // how it was drawn and what that took
    if (h.isPoints()) {
      if (traced) {
        std::fprintf(stderr, "tessera-render: %s holds points: --renderer embree draws triangles; use gl\n",
                     opt.dataset_dir.c_str());
        return 1;
      }
      PointStyle style;
      if (!pointStyleFor(h, opt.points, style, error)) {
        std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
        return 1;
      }
      PointRenderer points;
      if (!points.init(width, height, style, opt.arena_mib << 20, error)) {
        std::fprintf(stderr, "tessera-render: point renderer: %s\n", error.c_str());
        return 1;
      }
      for (int i = 0; i < opt.repeat; ++i) {
        const auto frame_start = std::chrono::steady_clock::now();
        frame = DatasetFrame{};
        drawPointLevels(reader, points, camera, frustum, selectLevels(frame), opt.skip_bad, frame);
        points.finish();
        frame_ms = msSince(frame_start);
      }
      image = points.readback();
      if (!writeImage(opt.output, image, error)) {
        std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
        return 1;
      }
      std::printf(
          "tessera-render: %s %dx%d, %s; point dataset %s: %llu points drawn as %s splats, %llu of them through "
          "the compute pass, %llu under a pixel as one-pixel points (%s, %u of %u leaves' levels wanted drawn, "
          "%u pass%s, %.1f MB read), "
          "frame with reads %.1f ms (drawing %.1f ms) -> %s\n",
          what.c_str(), width, height, camera_text.c_str(), opt.dataset_dir.c_str(),
          static_cast<unsigned long long>(frame.triangles), splatModeName(style.mode),
          static_cast<unsigned long long>(frame.splats_computed),
          static_cast<unsigned long long>(frame.points_as_pixels),
          opt.lod_error_px ? ("levels of detail at " + std::to_string(*opt.lod_error_px) + " px").c_str()
                           : "every leaf at level 0",
          frame.levels_drawn, frame.levels_wanted, frame.passes, frame.passes == 1 ? "" : "es", frame.bytes_read * 1e-6,
          frame_ms, frame.draw_ms, opt.output.c_str());
      if (opt.lod_error_px && !opt.tile) {
        // What each tile server draws of this camera: selection only.
        for (int t = 0; t < wall.tileCount(); ++t) {
          DatasetFrame tile_frame;
          const Frustum tile_frustum = tileFrustum(wall, camera, t);
          std::uint64_t drawn = 0, finest = 0;
          const std::vector<NodeKey> keys = lodLevels(h, wall, camera, tile_frustum, *opt.lod_error_px, tile_frame);
          for (const NodeKey& k : keys) drawn += h.nodes[k.node].levels[k.level].vertex_count;
          for (const NodeKey& k : finestLeaves(h, camera, tile_frustum, tile_frame)) {
            finest += h.nodes[k.node].levels[0].vertex_count;
          }
          std::printf(
              "tessera-render: tile %d at pixel %d,%d (%dx%d): %llu points in %zu node levels with LOD, %llu at "
              "the finest level\n",
              t, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t), wall.tile_width_px, wall.tile_height_px,
              static_cast<unsigned long long>(drawn), keys.size(), static_cast<unsigned long long>(finest));
        }
      }
      return 0;
    }
    if (traced) {
      auto device = std::make_shared<TraceDevice>(TraceDeviceOptions{opt.render_threads, 0});
      if (!device->init(error)) {
        std::fprintf(stderr, "tessera-render: ray tracer: %s\n", error.c_str());
        return 1;
      }
      NodeTracer tracer(device);
      if (!tracer.init(width, height, error)) {
        std::fprintf(stderr, "tessera-render: ray tracer: %s\n", error.c_str());
        return 1;
      }
      const auto build_start = std::chrono::steady_clock::now();
      std::vector<TracedLevel> levels;
      const std::vector<std::shared_ptr<const LevelScene>> scenes =
          buildLevelScenes(reader, device, selectLevels(frame), opt.skip_bad, levels, frame);
      load_ms = msSince(build_start);
      std::uint64_t scene_bytes = 0;
      for (const auto& scene : scenes) scene_bytes += scene->bytes();
      TracedRenderer renderer(
          [&](bool cull) {
            tracer.setCullBackFaces(cull);
            NodeTraceStats traced_stats;
            if (!tracer.draw(camera, frustum, levels, traced_stats, error)) throw InputError("ray tracer: " + error);
            return traced_stats.trace;
          },
          width, height);
      for (int i = 0; i < opt.repeat; ++i) back = drawMeasured(renderer, back_faces, [&] { renderer.draw(); });
      frame_ms = renderer.stats.frame_ms;
      image = tracer.image();
      char buffer[192];
      std::snprintf(buffer, sizeof buffer,
                    "ray-traced (embree, %d thread%s, packets of %d): reads and level BVHs (%.1f MiB) %.0f ms, "
                    "frame %.1f ms",
                    tracer.threads(), tracer.threads() == 1 ? "" : "s", tracer.packetWidth(),
                    static_cast<double>(scene_bytes) / (1 << 20), load_ms, frame_ms);
      frame_text = buffer;
    } else {
      NodeRenderer nodes;
      if (!nodes.init(width, height, {opt.arena_mib << 20, 0}, error)) {
        std::fprintf(stderr, "tessera-render: node renderer: %s\n", error.c_str());
        return 1;
      }
      for (int i = 0; i < opt.repeat; ++i) {
        back = drawMeasured(nodes, back_faces, [&] {
          const auto frame_start = std::chrono::steady_clock::now();
          frame = DatasetFrame{};
          drawDatasetLevels(reader, nodes, camera, frustum, selectLevels(frame), opt.skip_bad, frame);
          nodes.finish();
          frame_ms = msSince(frame_start);
        });
      }
      image = nodes.readback();
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "frame with reads %.1f ms", frame_ms);
      frame_text = buffer;
    }
    if (!writeImage(opt.output, image, error)) {
      std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
      return 1;
    }
    std::string drawn_text;
    char buffer[192];
    if (opt.lod_error_px) {
      std::snprintf(buffer, sizeof buffer,
                    "levels of detail at %g px: %u node levels (%u of them inner-node HLODs), %llu triangles "
                    "at the finest level",
                    *opt.lod_error_px, frame.levels_drawn, frame.inner_levels,
                    static_cast<unsigned long long>(frame.finest_triangles));
    } else {
      std::snprintf(buffer, sizeof buffer, "%u of %u leaves at level 0", frame.levels_drawn, frame.leaves_total);
    }
    drawn_text = buffer;
    if (frame.skipped_bad > 0) drawn_text += ", " + std::to_string(frame.skipped_bad) + " bad payloads left out";
    std::printf(
        "tessera-render: %s %dx%d, %s; dataset %s: %llu triangles drawn (%s, %u pass%s, %.1f MB read; %s), "
        "%s -> %s\n",
        what.c_str(), width, height, camera_text.c_str(), opt.dataset_dir.c_str(),
        static_cast<unsigned long long>(frame.triangles), drawn_text.c_str(), frame.passes,
        frame.passes == 1 ? "" : "es", frame.bytes_read * 1e-6, backFacesText(back_faces, back).c_str(),
        frame_text.c_str(), opt.output.c_str());
    if (opt.lod_error_px && !opt.tile) {
      // What each tile server draws of this camera (its own sub-frustum, the
      // same level-of-detail choice): selection only, no drawing.
      for (int t = 0; t < wall.tileCount(); ++t) {
        DatasetFrame tile_frame;
        const std::vector<NodeKey> keys =
            lodLevels(reader.hierarchy(), wall, camera, tileFrustum(wall, camera, t), *opt.lod_error_px, tile_frame);
        std::uint64_t triangles = 0;
        for (const NodeKey& k : keys) triangles += reader.hierarchy().nodes[k.node].levels[k.level].triangle_count;
        std::printf(
            "tessera-render: tile %d at pixel %d,%d (%dx%d): %llu triangles in %zu node levels with LOD, "
            "%llu at the finest level\n",
            t, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t), wall.tile_width_px, wall.tile_height_px,
            static_cast<unsigned long long>(triangles), keys.size(),
            static_cast<unsigned long long>(tile_frame.finest_triangles));
      }
    }
    return 0;
  }

  if (traced) {
    MeshTracer tracer(MeshTracerOptions{opt.render_threads, 0});
    if (!tracer.init(width, height, error)) {
      std::fprintf(stderr, "tessera-render: ray tracer: %s\n", error.c_str());
      return 1;
    }
    {
      const auto build_start = std::chrono::steady_clock::now();
      const bool built = tracer.setMesh(*mesh, error);
      mesh.reset();  // the tracer keeps its own copy
      load_ms += msSince(build_start);
      if (!built) {
        std::fprintf(stderr, "tessera-render: ray tracer: %s\n", error.c_str());
        return 1;
      }
    }
    TracedRenderer renderer(
        [&](bool cull) {
          tracer.setCullBackFaces(cull);
          return tracer.draw(camera, frustum);
        },
        width, height);
    BackFaceFrame back;
    for (int i = 0; i < opt.repeat; ++i) back = drawMeasured(renderer, back_faces, [&] { renderer.draw(); });
    if (!writeImage(opt.output, tracer.image(), error)) {
      std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
      return 1;
    }
    const TraceStats& stats = renderer.stats;
    std::printf(
        "tessera-render: %s %dx%d, %s; %s; ray-traced (embree, %d thread%s, packets of %d): %llu triangles in "
        "the BVH, %llu rays (%llu hit), %s, frame %.1f ms (%.2f M rays/s), scene load and BVH build %.0f ms -> "
        "%s\n",
        what.c_str(), width, height, camera_text.c_str(), scene_text.c_str(), tracer.threads(),
        tracer.threads() == 1 ? "" : "s", tracer.packetWidth(),
        static_cast<unsigned long long>(tracer.buildStats().triangles), static_cast<unsigned long long>(stats.rays),
        static_cast<unsigned long long>(stats.hits), backFacesText(back_faces, back).c_str(), stats.frame_ms,
        stats.frame_ms > 0.0 ? stats.rays / stats.frame_ms * 1e-3 : 0.0, load_ms, opt.output.c_str());
    return 0;
  }

  SceneRenderer renderer;
  if (!renderer.init(width, height, error)) {
    std::fprintf(stderr, "tessera-render: renderer: %s\n", error.c_str());
    return 1;
  }
  {
    const auto upload_start = std::chrono::steady_clock::now();
    renderer.setMesh(*mesh, opt.chunk_triangles);
    mesh.reset();  // the renderer keeps its own copy on the GPU
    load_ms += msSince(upload_start);
  }

  RenderStats stats;
  double frame_ms = 0.0;
  BackFaceFrame back;
  for (int i = 0; i < opt.repeat; ++i) {
    back = drawMeasured(renderer, back_faces, [&] {
      const auto frame_start = std::chrono::steady_clock::now();
      stats = renderer.draw(camera, frustum);
      renderer.finish();
      frame_ms = msSince(frame_start);
    });
  }
  const RgbImage image = renderer.readback();
  if (!writeImage(opt.output, image, error)) {
    std::fprintf(stderr, "tessera-render: %s\n", error.c_str());
    return 1;
  }

  std::printf(
      "tessera-render: %s %dx%d, %s; %s; %llu triangles drawn (%u of %u chunks, %s), cull %.2f ms, "
      "frame %.1f ms (%.2f M triangles/s), scene load and upload %.0f ms -> %s\n",
      what.c_str(), width, height, camera_text.c_str(), scene_text.c_str(),
      static_cast<unsigned long long>(stats.triangles), stats.chunks_drawn, stats.chunks_total,
      backFacesText(back_faces, back).c_str(), stats.cull_ms, frame_ms,
      frame_ms > 0.0 ? stats.triangles / frame_ms * 1e-3 : 0.0, load_ms, opt.output.c_str());
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) {
  try {
    return tessera::run(argc, argv);
  } catch (const tessera::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
  } catch (const tessera::InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tessera-render: %s\n", e.what());
  }
  return 1;
}
