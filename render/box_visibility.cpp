// Image-space box visibility for conservative visibility (cPLP, Klosowski and
// Silva 2001, as iWalk ch. 4.3.2 uses it with occlusion queries), plus the
// one-draw variant that writes a flag per box from the fragment shader with
// early fragment tests. Cost: O(boxes) on the CPU, the boxes' front-face
// pixels on the GL (mostly depth-rejected), one draw per box for queries or
// one draw per batch for flags.
#include "render/box_visibility.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdlib>

#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>

#include "common/clock.h"
#include "render/gl_common.h"

namespace tessera {
namespace {

// Corners c = x | y << 1 | z << 2 (0: min side, 1: max side), two triangles
// per face, counter-clockwise seen from outside the box.
const char* const kBoxVertexShader = R"(#version 450 core
layout(location = 0) in vec3 a_center;  // box centre - eye, world axes, metres
layout(location = 1) in vec3 a_half;    // half extents with the margin
layout(location = 0) uniform mat4 u_view_projection;  // projection * view rotation
flat out uint v_box;
const int kCorners[36] = int[36](0, 4, 6, 0, 6, 2,  1, 3, 7, 1, 7, 5,  0, 1, 5, 0, 5, 4,
                                 2, 6, 7, 2, 7, 3,  0, 2, 3, 0, 3, 1,  4, 5, 7, 4, 7, 6);
void main() {
  int c = kCorners[gl_VertexID];
  vec3 side = vec3((c & 1) != 0 ? 1.0 : -1.0, (c & 2) != 0 ? 1.0 : -1.0, (c & 4) != 0 ? 1.0 : -1.0);
  gl_Position = u_view_projection * vec4(a_center + side * a_half, 1.0);
  v_box = uint(gl_InstanceID);
}
)";

const char* const kQueryFragmentShader = R"(#version 450 core
void main() {}
)";

// early_fragment_tests: the depth test runs before the shader, so only
// fragments that pass it write (without it, a shader with side effects runs
// for every fragment).
const char* const kFlagFragmentShader = R"(#version 450 core
layout(early_fragment_tests) in;
flat in uint v_box;
layout(std430, binding = 0) buffer Flags { uint flags[]; };
void main() { flags[v_box] = 1u; }
)";

constexpr double kRelativeMargin = 1e-6;

struct BoxInstance {
  float center[3];
  float half[3];
};
static_assert(sizeof(BoxInstance) == 24);

}  // namespace

const char* boxTestMethodName(BoxTestMethod method) {
  switch (method) {
    case BoxTestMethod::kOcclusionQueries:
      return "occlusion queries";
    case BoxTestMethod::kFlagDraw:
      return "flag draw";
  }
  return "unknown";
}

struct BoxVisibilityTester::Impl {
  struct Batch {
    Ticket ticket = 0;
    bool busy = false;
    BoxTestMethod method = BoxTestMethod::kFlagDraw;
    std::vector<std::uint8_t> visible;  // per submitted box
    std::vector<std::uint32_t> drawn;   // submitted index of each drawn box
    std::vector<BoxInstance> instances;
    GLuint instance_buffer = 0, flag_buffer = 0;
    std::size_t capacity = 0;  // boxes both buffers hold
    std::vector<GLuint> queries;
    std::vector<GLuint> flags;  // readback of the flag buffer
    GLsync fence = nullptr;
  };

  GLuint query_program_ = 0, flag_program_ = 0, vertex_array_ = 0;
  std::vector<std::unique_ptr<Batch>> batches_;
  Ticket next_ticket_ = 1;

  ~Impl() {
    for (auto& batch : batches_) releaseBatch(*batch);
    if (query_program_ != 0) glDeleteProgram(query_program_);
    if (flag_program_ != 0) glDeleteProgram(flag_program_);
    if (vertex_array_ != 0) glDeleteVertexArrays(1, &vertex_array_);
  }

  static void releaseBatch(Batch& b) {
    if (b.fence != nullptr) glDeleteSync(b.fence);
    if (b.instance_buffer != 0) glDeleteBuffers(1, &b.instance_buffer);
    if (b.flag_buffer != 0) glDeleteBuffers(1, &b.flag_buffer);
    if (!b.queries.empty()) glDeleteQueries(static_cast<GLsizei>(b.queries.size()), b.queries.data());
    b = Batch();
  }

  Batch& freeBatch() {
    for (auto& batch : batches_) {
      if (!batch->busy) return *batch;
    }
    batches_.push_back(std::make_unique<Batch>());
    return *batches_.back();
  }

  Batch& find(Ticket ticket) {
    for (auto& batch : batches_) {
      if (batch->busy && batch->ticket == ticket) return *batch;
    }
    assert(false && "unknown or already collected visibility ticket");
    std::abort();
  }

  static void reserve(Batch& b, std::size_t boxes) {
    if (b.capacity >= boxes) return;
    std::size_t capacity = std::max<std::size_t>(b.capacity * 2, 64);
    while (capacity < boxes) capacity *= 2;
    if (b.instance_buffer != 0) glDeleteBuffers(1, &b.instance_buffer);
    if (b.flag_buffer != 0) glDeleteBuffers(1, &b.flag_buffer);
    glCreateBuffers(1, &b.instance_buffer);
    glNamedBufferStorage(b.instance_buffer, static_cast<GLsizeiptr>(capacity * sizeof(BoxInstance)), nullptr,
                         GL_DYNAMIC_STORAGE_BIT);
    glCreateBuffers(1, &b.flag_buffer);
    glNamedBufferStorage(b.flag_buffer, static_cast<GLsizeiptr>(capacity * sizeof(GLuint)), nullptr,
                         GL_DYNAMIC_STORAGE_BIT);
    b.capacity = capacity;
  }

  void collect(Batch& b, std::vector<std::uint8_t>& visible) {
    const std::size_t n = b.drawn.size();
    if (n > 0 && b.method == BoxTestMethod::kFlagDraw) {
      b.flags.resize(n);
      glGetNamedBufferSubData(b.flag_buffer, 0, static_cast<GLsizeiptr>(n * sizeof(GLuint)), b.flags.data());
      for (std::size_t i = 0; i < n; ++i) b.visible[b.drawn[i]] = b.flags[i] != 0;
    } else if (n > 0) {
      for (std::size_t i = 0; i < n; ++i) {
        GLuint any = 0;
        glGetQueryObjectuiv(b.queries[i], GL_QUERY_RESULT, &any);
        b.visible[b.drawn[i]] = any != 0;
      }
    }
    if (b.fence != nullptr) glDeleteSync(b.fence);
    b.fence = nullptr;
    visible.swap(b.visible);
    b.busy = false;
  }
};

BoxVisibilityTester::BoxVisibilityTester() : impl_(std::make_unique<Impl>()) {}
BoxVisibilityTester::~BoxVisibilityTester() = default;

bool BoxVisibilityTester::init(std::string& error) {
  Impl& s = *impl_;
  if (s.query_program_ == 0 && !gl::compileProgram(kBoxVertexShader, kQueryFragmentShader, s.query_program_, error)) {
    error = "box test (queries): " + error;
    return false;
  }
  if (s.flag_program_ == 0 && !gl::compileProgram(kBoxVertexShader, kFlagFragmentShader, s.flag_program_, error)) {
    error = "box test (flags): " + error;
    return false;
  }
  if (s.vertex_array_ == 0) {
    glCreateVertexArrays(1, &s.vertex_array_);
    for (GLuint attribute = 0; attribute < 2; ++attribute) {
      glEnableVertexArrayAttrib(s.vertex_array_, attribute);
      glVertexArrayAttribFormat(s.vertex_array_, attribute, 3, GL_FLOAT, GL_FALSE,
                                attribute == 0 ? offsetof(BoxInstance, center) : offsetof(BoxInstance, half));
      glVertexArrayAttribBinding(s.vertex_array_, attribute, 0);
    }
    glVertexArrayBindingDivisor(s.vertex_array_, 0, 1);
  }
  const GLenum gl_error = glGetError();
  if (gl_error != GL_NO_ERROR) {
    error = std::string("OpenGL error while creating the box test programs: ") + gl::errorName(gl_error);
    return false;
  }
  return true;
}

BoxVisibilityTester::Ticket BoxVisibilityTester::submit(BoxTestMethod method, const RenderTargetView& target,
                                                        const Camera& camera, const Frustum& frustum,
                                                        std::span<const Box3> boxes, BoxTestStats* stats) {
  Impl& s = *impl_;
  assert(s.flag_program_ != 0 && "BoxVisibilityTester::init() must succeed before submit()");
  assert(target.framebuffer != 0);
  const auto start = std::chrono::steady_clock::now();
  Impl::Batch& b = s.freeBatch();
  b.ticket = s.next_ticket_++;
  b.busy = true;
  b.method = method;
  b.visible.assign(boxes.size(), 0);
  b.drawn.clear();
  b.instances.clear();
  BoxTestStats local;
  local.boxes = static_cast<std::uint32_t>(boxes.size());

  // Classification in double, in camera space (each world box an oriented box).
  const BoxPlaneCuller culler(camera, frustum);
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Box3& box = boxes[i];
    assert(!box.empty());
    const glm::dvec3 center_rel = box.center() - camera.position;
    glm::dvec3 half = box.size() * 0.5;
    const double margin = kRelativeMargin * (glm::length(center_rel) + std::max({half.x, half.y, half.z}));
    half += glm::dvec3(margin);
    if (std::abs(center_rel.x) <= half.x && std::abs(center_rel.y) <= half.y && std::abs(center_rel.z) <= half.z) {
      b.visible[i] = 1;  // contains the eye
      ++local.visible_untested;
      continue;
    }
    const glm::dvec3 center_cam = culler.toCamera(box.center());
    if (!culler.mayBeVisible(center_cam, half)) {
      ++local.outside_frustum;
      continue;
    }
    const double reach_z = center_cam.z + std::abs(culler.axisCam(0).z) * half.x +
                           std::abs(culler.axisCam(1).z) * half.y + std::abs(culler.axisCam(2).z) * half.z;
    if (reach_z >= -frustum.near_m) {
      b.visible[i] = 1;  // crosses the near plane: its front faces may be clipped away
      ++local.visible_untested;
      continue;
    }
    b.drawn.push_back(static_cast<std::uint32_t>(i));
    b.instances.push_back(
        {{static_cast<float>(center_rel.x), static_cast<float>(center_rel.y), static_cast<float>(center_rel.z)},
         {static_cast<float>(half.x), static_cast<float>(half.y), static_cast<float>(half.z)}});
  }
  local.drawn = static_cast<std::uint32_t>(b.drawn.size());

  const std::size_t n = b.drawn.size();
  if (n > 0) {
    Impl::reserve(b, n);
    glNamedBufferSubData(b.instance_buffer, 0, static_cast<GLsizeiptr>(n * sizeof(BoxInstance)), b.instances.data());
    glVertexArrayVertexBuffer(s.vertex_array_, 0, b.instance_buffer, 0, sizeof(BoxInstance));

    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, target.framebuffer);
    glViewport(0, 0, target.width_px, target.height_px);
    glDisable(GL_SCISSOR_TEST);
    glDisable(GL_BLEND);
    glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_GEQUAL);
    glDepthMask(GL_FALSE);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    // The eye is outside every drawn box, so its front faces cover its whole
    // silhouette and are nearer than anything inside it.
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
    glFrontFace(GL_CCW);

    const glm::mat4 view_projection(projectionReversedZ(frustum) * viewRotation(camera));
    const GLuint program = method == BoxTestMethod::kFlagDraw ? s.flag_program_ : s.query_program_;
    glProgramUniformMatrix4fv(program, 0, 1, GL_FALSE, glm::value_ptr(view_projection));
    glUseProgram(program);
    glBindVertexArray(s.vertex_array_);
    if (method == BoxTestMethod::kFlagDraw) {
      const GLuint zero = 0;
      glClearNamedBufferSubData(b.flag_buffer, GL_R32UI, 0, static_cast<GLsizeiptr>(n * sizeof(GLuint)), GL_RED_INTEGER,
                                GL_UNSIGNED_INT, &zero);
      glBindBufferRange(GL_SHADER_STORAGE_BUFFER, 0, b.flag_buffer, 0, static_cast<GLsizeiptr>(n * sizeof(GLuint)));
      glDrawArraysInstanced(GL_TRIANGLES, 0, 36, static_cast<GLsizei>(n));
      // Shader writes must land before glGetNamedBufferSubData reads them.
      glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    } else {
      if (b.queries.size() < n) {
        const std::size_t old = b.queries.size();
        b.queries.resize(std::max(n, b.capacity));
        glGenQueries(static_cast<GLsizei>(b.queries.size() - old), b.queries.data() + old);
      }
      for (std::size_t i = 0; i < n; ++i) {
        glBeginQuery(GL_ANY_SAMPLES_PASSED_CONSERVATIVE, b.queries[i]);
        glDrawArraysInstancedBaseInstance(GL_TRIANGLES, 0, 36, 1, static_cast<GLuint>(i));
        glEndQuery(GL_ANY_SAMPLES_PASSED_CONSERVATIVE);
      }
    }
    glBindVertexArray(0);
    glUseProgram(0);
    glDisable(GL_CULL_FACE);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_GREATER);
    b.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    glFlush();  // start the work now; poll() never blocks
  }
  local.submit_ms = msSince(start);
  if (stats != nullptr) *stats = local;
  return b.ticket;
}

bool BoxVisibilityTester::poll(Ticket ticket, std::vector<std::uint8_t>& visible) {
  Impl::Batch& b = impl_->find(ticket);
  if (b.fence != nullptr) {
    const GLenum status = glClientWaitSync(b.fence, 0, 0);
    if (status != GL_ALREADY_SIGNALED && status != GL_CONDITION_SATISFIED) return false;
  }
  impl_->collect(b, visible);
  return true;
}

void BoxVisibilityTester::wait(Ticket ticket, std::vector<std::uint8_t>& visible) {
  Impl::Batch& b = impl_->find(ticket);
  if (b.fence != nullptr) {
    GLenum status = GL_TIMEOUT_EXPIRED;
    while (status != GL_ALREADY_SIGNALED && status != GL_CONDITION_SATISFIED) {
      status = glClientWaitSync(b.fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1'000'000'000ull);
      assert(status != GL_WAIT_FAILED);
      if (status == GL_WAIT_FAILED) break;
    }
  }
  impl_->collect(b, visible);
}

std::size_t BoxVisibilityTester::batchesInFlight() const {
  return static_cast<std::size_t>(
      std::count_if(impl_->batches_.begin(), impl_->batches_.end(), [](const auto& b) { return b->busy; }));
}

}  // namespace tessera
