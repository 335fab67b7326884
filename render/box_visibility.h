// Batched image-space visibility tests of boxes against the depth buffer the
// nodes drawn so far left behind: the tests that let cPLP (iWalk ch. 4.3.2)
// continue its front until it is empty. Two methods answer the same question:
//
//   kOcclusionQueries  one GL_ANY_SAMPLES_PASSED_CONSERVATIVE query and one
//                      draw per box;
//   kFlagDraw          one instanced draw of every box whose fragment shader
//                      (early_fragment_tests) sets the box's flag in a
//                      shader storage buffer.
//
// Both draw the boxes' front faces with depth test GL_GEQUAL (reversed-Z),
// depth and colour writes off, so the framebuffer is unchanged. Results are
// never waited for at submission: submit() ends the batch with a fence and a
// flush and returns a ticket; poll() answers without blocking once the fence
// has signalled (flags then come back with one glGetNamedBufferSubData, query
// results are then available), wait() blocks. Several batches may be in
// flight; the caller does other work (traverses the hierarchy, draws what an
// earlier batch found) between submit and collect.
//
// Conservative: a box with any pixel centre inside the tile where it is not
// behind the depth buffer is reported visible. Boxes are grown by a relative
// margin of 1e-6 of their distance and size (several float ulps), so that
// geometry lying on a box face, drawn through its own float transform, never
// hides its own box by rounding; ties at equal depth pass. Decided on the CPU
// without a draw: a box containing the eye, or one reaching in front of the
// near plane and passing the frustum test, is visible; a box outside the tile
// frustum is not visible.
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/camera.h"
#include "common/mesh.h"
#include "render/node_renderer.h"

namespace tessera {

enum class BoxTestMethod { kOcclusionQueries, kFlagDraw };
const char* boxTestMethodName(BoxTestMethod method);

struct BoxTestStats {
  std::uint32_t boxes = 0;
  std::uint32_t drawn = 0;             // sent to the GL
  std::uint32_t visible_untested = 0;  // contain the eye or reach the near plane
  std::uint32_t outside_frustum = 0;
  double submit_ms = 0.0;  // CPU time of submit()
};

class BoxVisibilityTester {
 public:
  using Ticket = std::uint64_t;

  BoxVisibilityTester();
  ~BoxVisibilityTester();
  BoxVisibilityTester(const BoxVisibilityTester&) = delete;
  BoxVisibilityTester& operator=(const BoxVisibilityTester&) = delete;

  // Needs a current OpenGL 4.5 core context: compiles the two programs.
  bool init(std::string& error);

  // Tests `boxes` (world metres, double) against the depth buffer of
  // `target` as it stands now, for the camera and the tile frustum (camera
  // space of `camera`) the depth buffer was drawn with. The boxes are copied;
  // the ticket is valid until poll() returned true or wait() returned.
  Ticket submit(BoxTestMethod method, const RenderTargetView& target, const Camera& camera, const Frustum& frustum,
                std::span<const Box3> boxes, BoxTestStats* stats = nullptr);
  // Without blocking: false while the GL has not finished the batch; true
  // once it has, with `visible` resized to the batch's box count and 1 for
  // each visible box, 0 for the others, in submission order.
  bool poll(Ticket ticket, std::vector<std::uint8_t>& visible);
  // Blocks until the batch is done, then as poll().
  void wait(Ticket ticket, std::vector<std::uint8_t>& visible);
  std::size_t batchesInFlight() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
