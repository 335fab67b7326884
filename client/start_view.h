// Where the client's cameras start and how deep they see: the interactive
// start (a path's first keyframe, or the view that fits the whole scene), the
// re-fit the R key asks for, and the depth range of every camera sent. The
// client never reads the scene; the fit comes from the bounds tile 0 reports
// (common/protocol.h, kSceneBounds) through common/camera_fit.h, the same
// code tessera-render fits its own scene with.
#pragma once

#include <optional>
#include <string>

#include <glm/vec3.hpp>

#include "client/client_options.h"
#include "common/camera.h"
#include "common/camera_fit.h"
#include "common/camera_path.h"
#include "common/mesh.h"
#include "common/wall.h"

namespace tessera::client {

struct StartView {
  Camera camera;                  // eye, orientation, fov and depth range
  glm::dvec3 up{0.0, 0.0, 1.0};   // the axis the fly camera turns about
  double focus_distance_m = 1.0;  // orbit pivot distance (CameraController)
};

// True when the run must hear the scene's bounds before its first camera:
// it plays the generated orbit (--orbit), or the depth range is not given
// whole (--near and --far), or it is interactive and neither `have_path` nor
// --eye with --target gives the start.
bool needsSceneBounds(const ClientOptions& options, bool have_path);

// --near and --far over fitDepthRange(*bounds). Without bounds both options
// must be given. Returns false and sets `error` (naming the options and the
// scene's value) when the result has far <= near.
bool resolveDepthRange(const ClientOptions& options, const std::optional<Box3>& bounds, DepthRange& depth,
                       std::string& error);

// Checks what the view options say on their own (--eye and --target apart,
// --up not zero nor along them), before any bounds are known.
bool checkViewOptions(const ClientOptions& options, std::string& error);

// The interactive start: the path's first keyframe, else the fitted view of
// `*bounds` (fitView() with --fov, else 50 degrees), every field overridden by
// its option; `depth` gives the range. Returns false and sets `error` when
// the result is no camera (eye on the target, up along the view) or the fit
// needs bounds that `bounds` lacks.
bool startView(const ClientOptions& options, const WallConfig& wall, const std::optional<CameraPath>& path,
               const std::optional<Box3>& bounds, const DepthRange& depth, StartView& view, std::string& error);

// The fitted view of `bounds` with field of view `fov_y_deg`, as a start: what
// the R key returns to.
StartView fittedStartView(const WallConfig& wall, const Box3& bounds, double fov_y_deg, const DepthRange& depth);

}  // namespace tessera::client
