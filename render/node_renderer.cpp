// Node levels in one GPU arena (best-fit sub-allocation, range_allocator.h),
// filled by budgeted incremental uploads and drawn one indexed draw per level
// relative to the eye (Cozzi and Ring, 3D Engine Design for Virtual Globes,
// 2011, ch. 5) with SceneRenderer's shading. Cost: O(log levels) per upload
// or release on the CPU, one interleaving pass over each level's vertices,
// and O(triangles drawn) on the GL.
#include "render/node_renderer.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cstring>
#include <deque>
#include <limits>
#include <unordered_map>
#include <vector>

#include "common/clock.h"
#include "render/gl_common.h"
#include "render/range_allocator.h"

namespace tessera {
namespace {

constexpr std::uint64_t kUnitBytes = sizeof(gl::PackedVertex);  // one arena unit is one vertex

struct KeyHash {
  std::size_t operator()(const NodeKey& k) const noexcept {
    return std::hash<std::uint64_t>()((static_cast<std::uint64_t>(k.node) << 32) | k.level);
  }
};

}  // namespace

const char* uploadResultName(UploadResult result) {
  switch (result) {
    case UploadResult::kQueued:
      return "queued";
    case UploadResult::kAlreadyPresent:
      return "already present";
    case UploadResult::kNoSpace:
      return "no space in the arena";
    case UploadResult::kTooLarge:
      return "larger than the arena";
    case UploadResult::kEmpty:
      return "empty";
  }
  return "unknown";
}

struct NodeRenderer::Impl {
  struct Level {
    glm::dvec3 origin_m{0.0};
    std::uint64_t start_unit = 0;  // also the base vertex
    std::uint64_t units = 0;
    std::uint32_t vertex_count = 0;
    std::uint32_t index_count = 0;
    // Upload progress; the geometry is dropped once both counts are complete.
    std::shared_ptr<const dataset::NodeGeometry> geometry;
    std::uint32_t vertices_done = 0;
    std::uint32_t indices_done = 0;
    bool resident() const { return geometry == nullptr; }
  };

  gl::RenderTarget target_;
  GLuint program_ = 0, vertex_array_ = 0, arena_ = 0;
  NodeRendererSettings settings_;
  RangeAllocator allocator_;
  std::unordered_map<NodeKey, Level, KeyHash> levels_;
  std::deque<NodeKey> queue_;  // levels with bytes still to copy, oldest first
  std::uint64_t pending_bytes_ = 0;
  std::vector<gl::PackedVertex> staging_;
  // Fixed by beginFrame().
  Camera camera_;
  glm::dmat4 projection_{1.0}, view_rotation_{1.0};
  // The levels drawn since beginFrame() or the last back pass, for the
  // next; the frame is open from beginFrame() until finish() or readback().
  std::vector<NodeKey> frame_keys_;

  ~Impl() { releaseGl(); }

  // Draws the resident levels among `keys` with the state already set.
  void drawLevels(std::span<const NodeKey> keys, NodeDrawStats& stats, std::vector<NodeKey>* drawn) {
    glUseProgram(program_);
    glBindVertexArray(vertex_array_);
    for (const NodeKey& key : keys) {
      const auto found = levels_.find(key);
      if (found == levels_.end() || !found->second.resident()) {
        ++stats.levels_not_resident;
        continue;
      }
      const Level& level = found->second;
      gl::setLitTransform(program_, projection_, view_rotation_, level.origin_m, camera_.position);
      const std::uint64_t first_index_byte = (level.start_unit + level.vertex_count) * kUnitBytes;
      glDrawElementsBaseVertex(GL_TRIANGLES, static_cast<GLsizei>(level.index_count), GL_UNSIGNED_INT,
                               reinterpret_cast<const void*>(static_cast<std::uintptr_t>(first_index_byte)),
                               static_cast<GLint>(level.start_unit));
      stats.triangles += level.index_count / 3;
      ++stats.levels_drawn;
      if (drawn) drawn->push_back(key);
    }
    glBindVertexArray(0);
    glUseProgram(0);
  }

  void releaseGl() {
    target_.release();
    if (vertex_array_ != 0) glDeleteVertexArrays(1, &vertex_array_);
    if (program_ != 0) glDeleteProgram(program_);
    if (arena_ != 0) glDeleteBuffers(1, &arena_);
    vertex_array_ = program_ = arena_ = 0;
    levels_.clear();
    queue_.clear();
    pending_bytes_ = 0;
    allocator_ = RangeAllocator();
  }

  static std::uint64_t levelBytes(const Level& l) {
    return static_cast<std::uint64_t>(l.vertex_count) * kUnitBytes +
           static_cast<std::uint64_t>(l.index_count) * sizeof(std::uint32_t);
  }
  static std::uint64_t bytesLeft(const Level& l) {
    return static_cast<std::uint64_t>(l.vertex_count - l.vertices_done) * kUnitBytes +
           static_cast<std::uint64_t>(l.index_count - l.indices_done) * sizeof(std::uint32_t);
  }

  // Copies up to `budget` bytes of `l`; returns the bytes copied.
  std::uint64_t copySome(Level& l, std::uint64_t budget) {
    const dataset::NodeGeometry& g = *l.geometry;
    std::uint64_t copied = 0;
    if (l.vertices_done < l.vertex_count) {
      const std::uint32_t n =
          static_cast<std::uint32_t>(std::min<std::uint64_t>(l.vertex_count - l.vertices_done, budget / kUnitBytes));
      staging_.resize(n);
      const bool has_normals = !g.normals.empty(), has_colors = !g.colors.empty();
      for (std::uint32_t i = 0; i < n; ++i) {
        const std::size_t v = l.vertices_done + i;
        gl::PackedVertex& out = staging_[i];
        std::memcpy(out.offset, &g.positions[v], sizeof out.offset);
        out.normal = has_normals ? g.normals[v] : 0u;
        const Rgba8 c = has_colors ? g.colors[v] : gl::kDefaultColor;
        out.color[0] = c.r;
        out.color[1] = c.g;
        out.color[2] = c.b;
        out.color[3] = c.a;
      }
      if (n > 0) {
        glNamedBufferSubData(arena_, static_cast<GLintptr>((l.start_unit + l.vertices_done) * kUnitBytes),
                             static_cast<GLsizeiptr>(n * kUnitBytes), staging_.data());
      }
      l.vertices_done += n;
      copied += n * kUnitBytes;
      budget -= n * kUnitBytes;
      if (l.vertices_done < l.vertex_count) return copied;
    }
    const std::uint32_t n = static_cast<std::uint32_t>(
        std::min<std::uint64_t>(l.index_count - l.indices_done, budget / sizeof(std::uint32_t)));
    if (n > 0) {
      const std::uint64_t offset = (l.start_unit + l.vertex_count) * kUnitBytes +
                                   static_cast<std::uint64_t>(l.indices_done) * sizeof(std::uint32_t);
      glNamedBufferSubData(arena_, static_cast<GLintptr>(offset), static_cast<GLsizeiptr>(n * sizeof(std::uint32_t)),
                           g.indices.data() + l.indices_done);
    }
    l.indices_done += n;
    copied += static_cast<std::uint64_t>(n) * sizeof(std::uint32_t);
    return copied;
  }
};

NodeRenderer::NodeRenderer() : impl_(std::make_unique<Impl>()) {}
NodeRenderer::~NodeRenderer() = default;

bool NodeRenderer::init(int width_px, int height_px, const NodeRendererSettings& settings, std::string& error) {
  Impl& s = *impl_;
  s.releaseGl();
  s.settings_ = settings;
  if (!s.target_.create(width_px, height_px, error)) return false;
  s.target_.backFaces().set(settings.back_faces, static_cast<std::uint64_t>(width_px) * height_px);
  if (!gl::createLitProgram(s.program_, error)) return false;
  s.vertex_array_ = gl::createPackedVertexArray();

  const std::uint64_t units = settings.arena_bytes / kUnitBytes;
  if (units == 0 || units > static_cast<std::uint64_t>(std::numeric_limits<GLint>::max())) {
    error = "node arena of " + std::to_string(settings.arena_bytes) + " bytes: expected 20 to " +
            std::to_string(static_cast<std::uint64_t>(std::numeric_limits<GLint>::max()) * kUnitBytes) + " bytes";
    return false;
  }
  glGetError();
  glCreateBuffers(1, &s.arena_);
  glNamedBufferStorage(s.arena_, static_cast<GLsizeiptr>(units * kUnitBytes), nullptr, GL_DYNAMIC_STORAGE_BIT);
  const GLenum gl_error = glGetError();
  if (gl_error != GL_NO_ERROR) {
    error = "glNamedBufferStorage of the " + std::to_string(units * kUnitBytes) +
            "-byte node arena failed: " + gl::errorName(gl_error);
    s.releaseGl();
    return false;
  }
  s.allocator_ = RangeAllocator(units);
  // Vertices and indices share the arena: binding 0 reads vertices from its
  // start, and each draw's base vertex is its level's first unit.
  glVertexArrayVertexBuffer(s.vertex_array_, 0, s.arena_, 0, static_cast<GLsizei>(kUnitBytes));
  glVertexArrayElementBuffer(s.vertex_array_, s.arena_);
  return true;
}

UploadResult NodeRenderer::upload(NodeKey key, const glm::dvec3& origin_m,
                                  std::shared_ptr<const dataset::NodeGeometry> geometry) {
  Impl& s = *impl_;
  assert(s.arena_ != 0 && "NodeRenderer::init() must succeed before upload()");
  assert(geometry != nullptr);
  const dataset::NodeGeometry& g = *geometry;
  assert(g.normals.empty() || g.normals.size() == g.positions.size());
  assert(g.colors.empty() || g.colors.size() == g.positions.size());
  assert(g.indices.size() % 3 == 0);
  if (s.levels_.count(key) != 0) return UploadResult::kAlreadyPresent;
  if (g.indices.empty()) return UploadResult::kEmpty;
  assert(g.positions.size() <= std::numeric_limits<std::uint32_t>::max() &&
         g.indices.size() <= std::numeric_limits<std::uint32_t>::max());

  Impl::Level level;
  level.origin_m = origin_m;
  level.vertex_count = static_cast<std::uint32_t>(g.positions.size());
  level.index_count = static_cast<std::uint32_t>(g.indices.size());
  level.units = (Impl::levelBytes(level) + kUnitBytes - 1) / kUnitBytes;
  if (level.units > s.allocator_.capacityUnits()) return UploadResult::kTooLarge;
  const std::optional<std::uint64_t> start = s.allocator_.allocate(level.units);
  if (!start) return UploadResult::kNoSpace;
  level.start_unit = *start;
  level.geometry = std::move(geometry);
  s.pending_bytes_ += Impl::levelBytes(level);
  s.levels_.emplace(key, std::move(level));
  s.queue_.push_back(key);
  return UploadResult::kQueued;
}

UploadStats NodeRenderer::pumpUploads() { return pumpUploads(impl_->settings_.upload_budget_bytes_per_frame); }

UploadStats NodeRenderer::pumpUploads(std::uint64_t budget_bytes) {
  Impl& s = *impl_;
  const auto start = std::chrono::steady_clock::now();
  UploadStats stats;
  // At least one vertex per call, so that any budget makes progress.
  std::uint64_t budget =
      budget_bytes == 0 ? std::numeric_limits<std::uint64_t>::max() : std::max<std::uint64_t>(budget_bytes, kUnitBytes);
  while (!s.queue_.empty() && budget >= sizeof(std::uint32_t)) {
    const auto found = s.levels_.find(s.queue_.front());
    if (found == s.levels_.end() || found->second.resident()) {  // released, or released and re-queued
      s.queue_.pop_front();
      continue;
    }
    Impl::Level& level = found->second;
    const std::uint64_t copied = s.copySome(level, budget);
    stats.bytes += copied;
    budget -= copied;
    s.pending_bytes_ -= copied;
    if (level.vertices_done == level.vertex_count && level.indices_done == level.index_count) {
      level.geometry.reset();
      ++stats.levels_completed;
      s.queue_.pop_front();
    } else if (copied == 0) {
      break;  // the rest of the budget is smaller than one vertex
    }
  }
  for (const NodeKey& key : s.queue_) {
    const auto found = s.levels_.find(key);
    stats.levels_pending += found != s.levels_.end() && !found->second.resident();
  }
  stats.upload_ms = msSince(start);
  return stats;
}

void NodeRenderer::release(NodeKey key) {
  Impl& s = *impl_;
  const auto found = s.levels_.find(key);
  if (found == s.levels_.end()) return;
  Impl::Level& level = found->second;
  if (!level.resident()) {
    s.pending_bytes_ -= Impl::bytesLeft(level);
    const auto entry = std::find(s.queue_.begin(), s.queue_.end(), key);
    if (entry != s.queue_.end()) s.queue_.erase(entry);
  }
  s.allocator_.free(level.start_unit, level.units);
  s.levels_.erase(found);
}

void NodeRenderer::releaseAll() {
  Impl& s = *impl_;
  for (const auto& [key, level] : s.levels_) s.allocator_.free(level.start_unit, level.units);
  s.levels_.clear();
  s.queue_.clear();
  s.pending_bytes_ = 0;
}

bool NodeRenderer::isResident(NodeKey key) const {
  const auto found = impl_->levels_.find(key);
  return found != impl_->levels_.end() && found->second.resident();
}
bool NodeRenderer::isPresent(NodeKey key) const { return impl_->levels_.count(key) != 0; }
std::uint64_t NodeRenderer::arenaBytes() const { return impl_->allocator_.capacityUnits() * kUnitBytes; }
std::uint64_t NodeRenderer::usedBytes() const { return impl_->allocator_.usedUnits() * kUnitBytes; }
std::uint64_t NodeRenderer::largestFreeBytes() const { return impl_->allocator_.largestFreeUnits() * kUnitBytes; }
std::size_t NodeRenderer::levelCount() const { return impl_->levels_.size(); }
std::uint64_t NodeRenderer::pendingUploadBytes() const { return impl_->pending_bytes_; }

void NodeRenderer::beginFrame(const Camera& camera, const Frustum& frustum) {
  Impl& s = *impl_;
  assert(s.target_.framebuffer() != 0 && "NodeRenderer::init() must succeed before beginFrame()");
  s.camera_ = camera;
  s.projection_ = projectionReversedZ(frustum);
  s.view_rotation_ = viewRotation(camera);
  s.target_.beginFrame();
  s.frame_keys_.clear();
}

NodeDrawStats NodeRenderer::draw(std::span<const NodeKey> keys) {
  Impl& s = *impl_;
  assert(s.target_.framebuffer() != 0 && "NodeRenderer::init() must succeed before draw()");
  const auto start = std::chrono::steady_clock::now();
  NodeDrawStats stats;
  // Other passes (box tests) change state between draws of one frame.
  s.target_.bindForDrawing();
  s.drawLevels(keys, stats, &s.frame_keys_);
  stats.draw_ms = msSince(start);
  return stats;
}

void NodeRenderer::coverInBackPass(std::span<const NodeKey> keys) {
  Impl& s = *impl_;
  if (!s.target_.frameOpen() || !s.target_.backFaces().wantsBackPass()) return;
  for (const NodeKey& k : keys) {
    if (isResident(k)) s.frame_keys_.push_back(k);
  }
}

NodeDrawStats NodeRenderer::drawBackPass() {
  Impl& s = *impl_;
  NodeDrawStats stats;
  if (!s.target_.frameOpen() || s.frame_keys_.empty() || !s.target_.backFaces().wantsBackPass()) return stats;
  const auto start = std::chrono::steady_clock::now();
  const gl::BackFacePolicy& policy = s.target_.backFaces();
  std::erase_if(s.frame_keys_, [&](const NodeKey& k) { return !policy.passCovers(k.node); });
  s.target_.bindForDrawing();
  s.target_.backFaces().beginBackPass();
  s.drawLevels(s.frame_keys_, stats, nullptr);
  s.target_.backFaces().endBackPass();
  s.frame_keys_.clear();
  stats.draw_ms = msSince(start);
  return stats;
}

BackFaceFrame NodeRenderer::backFaces() const { return impl_->target_.lastBackFaces(); }

void NodeRenderer::setBackFaces(BackFaces mode) {
  Impl& s = *impl_;
  s.settings_.back_faces = mode;
  s.target_.backFaces().set(mode, static_cast<std::uint64_t>(s.target_.width()) * s.target_.height());
}

void NodeRenderer::endPass() {
  drawBackPass();
  glFinish();
}

void NodeRenderer::finish() {
  drawBackPass();
  impl_->target_.endFrame();
}

RgbImage NodeRenderer::readback() {
  assert(impl_->target_.framebuffer() != 0 && "NodeRenderer::init() must succeed before readback()");
  finish();
  return impl_->target_.readback();
}

RenderTargetView NodeRenderer::target() const {
  return {impl_->target_.framebuffer(), impl_->target_.width(), impl_->target_.height()};
}

}  // namespace tessera
