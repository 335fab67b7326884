// The window platform of a build without GLFW (TESSERA_WITH_GLFW=OFF): there
// is none, so callers fall back to headless or report that windows are off.
// Cost: nothing.
#include "render/platform.h"

namespace tessera {

std::unique_ptr<Platform> makeWindowPlatform(const WindowOptions& /*options*/) { return nullptr; }

}  // namespace tessera
