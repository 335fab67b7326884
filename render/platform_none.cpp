// The platform of a headless tile that makes its pixels on the CPU (a
// ray-traced tile): no OpenGL context at all, so such a tile runs on a host
// without EGL or Mesa. Nothing to create, show or close.
#include "render/platform.h"

namespace tessera {
namespace {

class NoContextPlatform final : public Platform {
 public:
  bool init(int, int, std::string&) override { return true; }
  void present(unsigned, int, int) override {}
  bool showsFrames() const override { return false; }
  bool pollCloseRequested() override { return false; }
  const char* name() const override { return "headless, no OpenGL context"; }
};

}  // namespace

std::unique_ptr<Platform> makeNoContextPlatform() { return std::make_unique<NoContextPlatform>(); }

}  // namespace tessera
