// Encoding and validating decoding of the wire protocol (common/protocol.h).
// Byte-order explicit, field by field, so the format is the same on every
// host; the decoder checks every length before it reads and treats every
// received byte as untrusted. Cost: O(frame bytes).
#include "common/protocol.h"

#include "common/byte_io.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <type_traits>

namespace tessera::proto {
namespace {

class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  template <typename T>
  T get() {
    T value{};
    if (pos_ + sizeof(T) > n_) {
      short_ = true;
      return value;
    }
    std::memcpy(&value, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  std::size_t remaining() const { return n_ - pos_; }
  const std::uint8_t* cursor() const { return p_ + pos_; }
  bool ok() const { return !short_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  bool short_ = false;
};

constexpr double kPi = 3.14159265358979323846;
constexpr std::size_t kHelloBytes = 24;
constexpr std::size_t kStatsBytes = 140;
constexpr std::size_t kThumbHeaderBytes = 24;
constexpr std::size_t kWelcomeBytes = 12;
constexpr std::size_t kCameraBytes = 116;
constexpr std::size_t kControlBytes = 12;
constexpr std::size_t kSceneBoundsBytes = 60;
constexpr std::size_t kChallengeBytes = 32;
constexpr std::size_t kTileProofBytes = 68;
constexpr std::size_t kClientProofBytes = 32;
static_assert(kHeaderBytes + kCameraBytes <= kMaxCameraFrameBytes);
static_assert(kHeaderBytes + kCameraBytes == kMaxCameraFrameBytes, "a camera frame uses all of its 128 bytes");

MessageType typeOfImpl(const Message& m) {
  struct V {
    MessageType operator()(const Hello&) { return MessageType::kHello; }
    MessageType operator()(const FrameStats&) { return MessageType::kFrameStats; }
    MessageType operator()(const Thumbnail&) { return MessageType::kThumbnail; }
    MessageType operator()(const Welcome&) { return MessageType::kWelcome; }
    MessageType operator()(const CameraMsg&) { return MessageType::kCamera; }
    MessageType operator()(const Control&) { return MessageType::kControl; }
    MessageType operator()(const SceneBounds&) { return MessageType::kSceneBounds; }
    MessageType operator()(const Challenge&) { return MessageType::kChallenge; }
    MessageType operator()(const TileProof&) { return MessageType::kTileProof; }
    MessageType operator()(const ClientProof&) { return MessageType::kClientProof; }
  };
  return std::visit(V{}, m);
}

void encodePayload(const Message& m, ByteWriter& w) {
  if (auto* h = std::get_if<Hello>(&m)) {
    w.put(h->tile), w.put(h->tile_count), w.put(h->tile_width_px), w.put(h->tile_height_px);
    w.put(h->thumb_width_px), w.put(h->thumb_height_px);
  } else if (auto* s = std::get_if<FrameStats>(&m)) {
    w.put(s->tile), w.put(s->frame), w.put(s->seq), w.put(s->triangles);
    w.put(s->chunks_drawn), w.put(s->chunks_total);
    w.put(s->sync_ms), w.put(s->cull_ms), w.put(s->draw_ms), w.put(s->readback_ms);
    w.put(s->barrier_ms), w.put(s->frame_ms);
    w.put(s->nodes_visible), w.put(s->nodes_drawn), w.put(s->stalls), w.put(s->cache_hits), w.put(s->cache_misses);
    w.put(s->bytes_demand), w.put(s->bytes_prefetch), w.put(s->resident_bytes);
    w.put(s->visibility_ms), w.put(s->fetch_wait_ms), w.put(s->cpu_ms);
    w.put(s->back_pixels), w.put(s->back_pass), w.put(s->late_draws);
    w.put(s->refine), w.put(s->lod_px);
  } else if (auto* t = std::get_if<Thumbnail>(&m)) {
    w.put(t->tile), w.put(t->frame), w.put(t->seq), w.put(t->width), w.put(t->height);
    w.putBytes(t->rgb.data(), t->rgb.size());
  } else if (auto* wl = std::get_if<Welcome>(&m)) {
    w.put(wl->session), w.put(wl->tile_count);
  } else if (auto* c = std::get_if<CameraMsg>(&m)) {
    w.put(c->seq), w.put(c->head ? c->flags | kCameraHead : c->flags & ~kCameraHead);
    const Camera& cam = c->camera;
    w.put(cam.position.x), w.put(cam.position.y), w.put(cam.position.z);
    w.put(cam.orientation.w), w.put(cam.orientation.x), w.put(cam.orientation.y), w.put(cam.orientation.z);
    w.put(cam.fov_y_rad), w.put(cam.near_m), w.put(cam.far_m);
    glm::vec3 head_position(0.0f), head_xyz(0.0f);
    if (c->head) {
      head_position = glm::vec3(c->head->position);
      // The quaternion with w >= 0 (q and -q are the same rotation).
      const glm::dquat q = glm::normalize(c->head->orientation);
      head_xyz = glm::vec3(q.w < 0 ? -q.x : q.x, q.w < 0 ? -q.y : q.y, q.w < 0 ? -q.z : q.z);
    }
    w.put(head_position.x), w.put(head_position.y), w.put(head_position.z);
    w.put(head_xyz.x), w.put(head_xyz.y), w.put(head_xyz.z);
  } else if (auto* k = std::get_if<Control>(&m)) {
    w.put(static_cast<std::uint32_t>(k->command)), w.put(k->argument);
  } else if (auto* b = std::get_if<SceneBounds>(&m)) {
    w.put(b->tile), w.put(b->triangles);
    w.put(b->min.x), w.put(b->min.y), w.put(b->min.z), w.put(b->max.x), w.put(b->max.y), w.put(b->max.z);
  } else if (auto* ch = std::get_if<Challenge>(&m)) {
    w.putBytes(ch->client_nonce.data(), ch->client_nonce.size());
  } else if (auto* tp = std::get_if<TileProof>(&m)) {
    w.put(tp->tile);
    w.putBytes(tp->tile_nonce.data(), tp->tile_nonce.size());
    w.putBytes(tp->proof.data(), tp->proof.size());
  } else if (auto* cp = std::get_if<ClientProof>(&m)) {
    w.putBytes(cp->proof.data(), cp->proof.size());
  }
}

std::string hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}

bool isKnownType(std::uint16_t t) {
  switch (static_cast<MessageType>(t)) {
    case MessageType::kHello:
    case MessageType::kFrameStats:
    case MessageType::kThumbnail:
    case MessageType::kWelcome:
    case MessageType::kCamera:
    case MessageType::kControl:
    case MessageType::kSceneBounds:
    case MessageType::kTileProof:
    case MessageType::kChallenge:
    case MessageType::kClientProof:
      return true;
  }
  return false;
}

// Checks the payload length a type allows before any payload byte is read.
bool lengthAllowed(MessageType type, std::uint32_t length, std::string& error) {
  std::size_t expected = 0;
  switch (type) {
    case MessageType::kHello:
      expected = kHelloBytes;
      break;
    case MessageType::kFrameStats:
      expected = kStatsBytes;
      break;
    case MessageType::kWelcome:
      expected = kWelcomeBytes;
      break;
    case MessageType::kCamera:
      expected = kCameraBytes;
      break;
    case MessageType::kControl:
      expected = kControlBytes;
      break;
    case MessageType::kSceneBounds:
      expected = kSceneBoundsBytes;
      break;
    case MessageType::kChallenge:
      expected = kChallengeBytes;
      break;
    case MessageType::kTileProof:
      expected = kTileProofBytes;
      break;
    case MessageType::kClientProof:
      expected = kClientProofBytes;
      break;
    case MessageType::kThumbnail:
      if (length < kThumbHeaderBytes) {
        error = "thumbnail payload of " + std::to_string(length) + " bytes is shorter than its 24-byte header";
        return false;
      }
      return true;
  }
  if (length != expected) {
    error = std::string(messageTypeName(type)) + " payload must be " + std::to_string(expected) +
            " bytes, length field says " + std::to_string(length);
    return false;
  }
  return true;
}

bool decodePayload(MessageType type, const std::uint8_t* p, std::size_t n, Message& out, std::string& error) {
  Reader r(p, n);
  switch (type) {
    case MessageType::kHello: {
      Hello h;
      h.tile = r.get<std::uint32_t>(), h.tile_count = r.get<std::uint32_t>();
      h.tile_width_px = r.get<std::uint32_t>(), h.tile_height_px = r.get<std::uint32_t>();
      h.thumb_width_px = r.get<std::uint32_t>(), h.thumb_height_px = r.get<std::uint32_t>();
      if (h.tile_count == 0 || h.tile >= h.tile_count) {
        error = "hello names tile " + std::to_string(h.tile) + " of " + std::to_string(h.tile_count);
        return false;
      }
      if (h.tile_width_px == 0 || h.tile_height_px == 0 || h.tile_width_px > 16384 || h.tile_height_px > 16384 ||
          h.thumb_width_px > h.tile_width_px || h.thumb_height_px > h.tile_height_px) {
        error = "hello has impossible tile or thumbnail sizes";
        return false;
      }
      out = h;
      break;
    }
    case MessageType::kFrameStats: {
      FrameStats s;
      s.tile = r.get<std::uint32_t>(), s.frame = r.get<std::uint64_t>(), s.seq = r.get<std::uint64_t>();
      s.triangles = r.get<std::uint64_t>();
      s.chunks_drawn = r.get<std::uint32_t>(), s.chunks_total = r.get<std::uint32_t>();
      s.sync_ms = r.get<float>(), s.cull_ms = r.get<float>(), s.draw_ms = r.get<float>();
      s.readback_ms = r.get<float>(), s.barrier_ms = r.get<float>(), s.frame_ms = r.get<float>();
      s.nodes_visible = r.get<std::uint32_t>(), s.nodes_drawn = r.get<std::uint32_t>();
      s.stalls = r.get<std::uint32_t>(), s.cache_hits = r.get<std::uint32_t>(), s.cache_misses = r.get<std::uint32_t>();
      s.bytes_demand = r.get<std::uint64_t>(), s.bytes_prefetch = r.get<std::uint64_t>();
      s.resident_bytes = r.get<std::uint64_t>();
      s.visibility_ms = r.get<float>(), s.fetch_wait_ms = r.get<float>(), s.cpu_ms = r.get<float>();
      s.back_pixels = r.get<std::int64_t>(), s.back_pass = r.get<std::uint32_t>();
      s.late_draws = r.get<std::uint32_t>();
      s.refine = r.get<std::uint32_t>(), s.lod_px = r.get<float>();
      if (s.refine > (kRefineRest | kRefineExact)) {
        error = "frame statistics hold refine " + std::to_string(s.refine) + " (bits 1 and 2 only)";
        return false;
      }
      if (!(s.lod_px >= 0.0f) || !std::isfinite(s.lod_px)) {
        error = "frame statistics hold lod_px " + std::to_string(s.lod_px) + " (finite, >= 0)";
        return false;
      }
      if (s.back_pixels < -1 || s.back_pass > kBackPassDrawn ||
          (s.back_pass == kBackPassNone) != (s.back_pixels == -1)) {
        error = "frame statistics hold back_pixels " + std::to_string(s.back_pixels) + " with back_pass " +
                std::to_string(s.back_pass) + " (-1 exactly without a back pass, back_pass 0..3)";
        return false;
      }
      for (float v : {s.sync_ms, s.cull_ms, s.draw_ms, s.readback_ms, s.barrier_ms, s.frame_ms, s.visibility_ms,
                      s.fetch_wait_ms, s.cpu_ms}) {
        if (!std::isfinite(v)) {
          error = "frame statistics hold a non-finite time";
          return false;
        }
      }
      out = s;
      break;
    }
    case MessageType::kThumbnail: {
      Thumbnail t;
      t.tile = r.get<std::uint32_t>(), t.frame = r.get<std::uint64_t>(), t.seq = r.get<std::uint64_t>();
      t.width = r.get<std::uint16_t>(), t.height = r.get<std::uint16_t>();
      const std::size_t pixels = std::size_t{t.width} * t.height * 3;
      if (r.remaining() != pixels) {
        error = "thumbnail of " + std::to_string(t.width) + "x" + std::to_string(t.height) + " needs " +
                std::to_string(pixels) + " pixel bytes, frame carries " + std::to_string(r.remaining());
        return false;
      }
      t.rgb.assign(r.cursor(), r.cursor() + pixels);
      out = std::move(t);
      break;
    }
    case MessageType::kWelcome: {
      Welcome w;
      w.session = r.get<std::uint64_t>(), w.tile_count = r.get<std::uint32_t>();
      if (w.session == 0 || w.session >= kMaxSequence) {
        error = "welcome session " + std::to_string(w.session) + " is outside 1..2^63-1";
        return false;
      }
      out = w;
      break;
    }
    case MessageType::kCamera: {
      CameraMsg c;
      c.seq = r.get<std::uint64_t>(), c.flags = r.get<std::uint32_t>();
      if (c.seq == 0 || c.seq >= kMaxSequence) {
        error = "camera seq " + std::to_string(c.seq) + " is outside 1..2^63-1";
        return false;
      }
      Camera& cam = c.camera;
      cam.position.x = r.get<double>(), cam.position.y = r.get<double>(), cam.position.z = r.get<double>();
      cam.orientation.w = r.get<double>(), cam.orientation.x = r.get<double>();
      cam.orientation.y = r.get<double>(), cam.orientation.z = r.get<double>();
      cam.fov_y_rad = r.get<double>(), cam.near_m = r.get<double>(), cam.far_m = r.get<double>();
      const double q2 = cam.orientation.w * cam.orientation.w + cam.orientation.x * cam.orientation.x +
                        cam.orientation.y * cam.orientation.y + cam.orientation.z * cam.orientation.z;
      const bool finite = std::isfinite(cam.position.x) && std::isfinite(cam.position.y) &&
                          std::isfinite(cam.position.z) && std::isfinite(q2);
      if (!finite || std::abs(q2 - 1.0) > 1e-6) {
        error = "camera " + std::to_string(c.seq) + " has a non-finite position or a non-unit orientation";
        return false;
      }
      if (!(cam.fov_y_rad > 0.0 && cam.fov_y_rad < kPi) || !(cam.near_m > 0.0) || !(cam.far_m > cam.near_m) ||
          !std::isfinite(cam.far_m)) {
        error = "camera " + std::to_string(c.seq) + " needs 0 < fov_y_rad < pi and 0 < near_m < far_m < infinity";
        return false;
      }
      if (c.flags & ~(kCameraCapture | kCameraHead)) {
        error = "camera " + std::to_string(c.seq) + " has unknown flags " + hex32(c.flags);
        return false;
      }
      float head[6];
      for (float& v : head) v = r.get<float>();
      const double xyz2 = static_cast<double>(head[3]) * head[3] + static_cast<double>(head[4]) * head[4] +
                          static_cast<double>(head[5]) * head[5];
      bool head_ok = xyz2 <= 1.0 + 1e-6;
      for (int i = 0; i < 3; ++i) head_ok = head_ok && std::abs(head[i]) <= kMaxHeadM;  // false for NaN too
      if (!(c.flags & kCameraHead)) {
        for (float v : head) head_ok = head_ok && v == 0.0f;
      }
      if (!head_ok) {
        error = "camera " + std::to_string(c.seq) +
                ((c.flags & kCameraHead) ? " has a head outside +-1e4 m or a non-unit head orientation"
                                         : " has head fields without kCameraHead");
        return false;
      }
      if (c.flags & kCameraHead) {
        HeadPose pose;
        pose.position = glm::dvec3(head[0], head[1], head[2]);
        pose.orientation = glm::dquat(std::sqrt(std::max(0.0, 1.0 - xyz2)), head[3], head[4], head[5]);
        c.head = pose;
      }
      out = c;
      break;
    }
    case MessageType::kControl: {
      Control k;
      const std::uint32_t command = r.get<std::uint32_t>();
      k.argument = r.get<std::uint64_t>();
      if (command != static_cast<std::uint32_t>(ControlCommand::kQuit)) {
        error = "unknown control command " + std::to_string(command);
        return false;
      }
      k.command = static_cast<ControlCommand>(command);
      out = k;
      break;
    }
    case MessageType::kSceneBounds: {
      SceneBounds b;
      b.tile = r.get<std::uint32_t>(), b.triangles = r.get<std::uint64_t>();
      b.min.x = r.get<double>(), b.min.y = r.get<double>(), b.min.z = r.get<double>();
      b.max.x = r.get<double>(), b.max.y = r.get<double>(), b.max.z = r.get<double>();
      bool within = true, ordered = true, zero = true;
      for (int a = 0; a < 3; ++a) {
        for (double v : {b.min[a], b.max[a]}) {
          within = within && std::isfinite(v) && std::abs(v) <= kMaxBoundsM;
          zero = zero && v == 0.0;
        }
        ordered = ordered && b.min[a] <= b.max[a];
      }
      if (!within) {
        error = "scene bounds hold a coordinate that is not finite or beyond +-1e12 m";
        return false;
      }
      if (b.triangles > 0 && !ordered) {
        error = "scene bounds of " + std::to_string(b.triangles) + " triangles have min > max on an axis";
        return false;
      }
      if (b.triangles == 0 && !zero) {
        error = "scene bounds of 0 triangles must have all six coordinates 0";
        return false;
      }
      out = b;
      break;
    }
    case MessageType::kChallenge: {
      Challenge c;
      c.client_nonce = r.get<std::array<std::uint8_t, 32>>();
      out = c;
      break;
    }
    case MessageType::kTileProof: {
      TileProof t;
      t.tile = r.get<std::uint32_t>();
      t.tile_nonce = r.get<std::array<std::uint8_t, 32>>();
      t.proof = r.get<std::array<std::uint8_t, 32>>();
      out = t;
      break;
    }
    case MessageType::kClientProof: {
      ClientProof c;
      c.proof = r.get<std::array<std::uint8_t, 32>>();
      out = c;
      break;
    }
  }
  if (!r.ok()) {  // unreachable after lengthAllowed(); kept as a guard
    error = "payload shorter than its fields";
    return false;
  }
  return true;
}

}  // namespace

MessageType typeOfMessage(const Message& message) { return typeOfImpl(message); }

const char* messageTypeName(MessageType type) {
  switch (type) {
    case MessageType::kHello:
      return "hello";
    case MessageType::kFrameStats:
      return "frame-stats";
    case MessageType::kThumbnail:
      return "thumbnail";
    case MessageType::kWelcome:
      return "welcome";
    case MessageType::kCamera:
      return "camera";
    case MessageType::kControl:
      return "control";
    case MessageType::kSceneBounds:
      return "scene-bounds";
    case MessageType::kChallenge:
      return "challenge";
    case MessageType::kTileProof:
      return "tile-proof";
    case MessageType::kClientProof:
      return "client-proof";
  }
  return "unknown";
}

SceneBounds sceneBoundsMessage(const Box3& box, std::uint64_t triangles) {
  SceneBounds b;
  if (triangles == 0 || box.empty()) return b;
  for (int a = 0; a < 3; ++a) {
    for (double v : {box.min[a], box.max[a]}) {
      if (!(std::abs(v) <= kMaxBoundsM)) return b;
    }
  }
  b.triangles = triangles;
  b.min = box.min;
  b.max = box.max;
  return b;
}

Box3 boxOf(const SceneBounds& bounds) {
  Box3 box;
  if (bounds.triangles == 0) return box;
  box.min = bounds.min;
  box.max = bounds.max;
  return box;
}

std::vector<std::uint8_t> encode(const Message& message) {
  std::vector<std::uint8_t> out;
  ByteWriter w(out);
  w.put(kMagic);
  w.put(kProtocolVersion);
  w.put(static_cast<std::uint16_t>(typeOfImpl(message)));
  w.put(std::uint32_t{0});  // length, patched below
  encodePayload(message, w);
  const std::uint32_t length = static_cast<std::uint32_t>(out.size() - kHeaderBytes);
  std::memcpy(out.data() + 8, &length, sizeof length);
  return out;
}

void FrameDecoder::feed(const std::uint8_t* data, std::size_t size) {
  if (failed_) return;
  // Drop consumed bytes before growing, so the buffer holds at most one frame
  // plus whatever arrived with it.
  if (read_pos_ > 0) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(read_pos_));
    read_pos_ = 0;
  }
  buffer_.insert(buffer_.end(), data, data + size);
}

FrameDecoder::Result FrameDecoder::fail(std::string why) {
  failed_ = true;
  error_ = std::move(why);
  buffer_.clear();
  read_pos_ = 0;
  return Result::kError;
}

FrameDecoder::Result FrameDecoder::next(Message& out) {
  if (failed_) return Result::kError;
  const std::size_t available = buffer_.size() - read_pos_;
  const std::uint8_t* p = buffer_.data() + read_pos_;
  // Validate the header fields as soon as their bytes are here, so a stream of
  // garbage is refused without waiting for a length it lies about.
  if (available >= 4) {
    std::uint32_t magic;
    std::memcpy(&magic, p, 4);
    if (magic != kMagic) {
      return fail("bad magic " + hex32(magic) + " at stream offset " + std::to_string(offset_) + " (expected " +
                  hex32(kMagic) + ")");
    }
  }
  if (available < kHeaderBytes) return Result::kNeedMore;
  std::uint16_t version, type;
  std::uint32_t length;
  std::memcpy(&version, p + 4, 2);
  std::memcpy(&type, p + 6, 2);
  std::memcpy(&length, p + 8, 4);
  const std::string where = " at stream offset " + std::to_string(offset_);
  if (version != kProtocolVersion) {
    return fail("protocol version " + std::to_string(version) + where + "; this build speaks version " +
                std::to_string(kProtocolVersion));
  }
  if (!isKnownType(type)) return fail("unknown message type " + std::to_string(type) + where);
  if (length > kMaxPayloadBytes) {
    return fail("length " + std::to_string(length) + where + " exceeds the limit of " +
                std::to_string(kMaxPayloadBytes) + " bytes");
  }
  std::string why;
  if (!lengthAllowed(static_cast<MessageType>(type), length, why)) return fail(why + where);
  if (available < kHeaderBytes + length) return Result::kNeedMore;
  if (!decodePayload(static_cast<MessageType>(type), p + kHeaderBytes, length, out, why)) {
    return fail(why + where);
  }
  read_pos_ += kHeaderBytes + length;
  offset_ += kHeaderBytes + length;
  return Result::kMessage;
}

bool decodeFrame(const std::uint8_t* data, std::size_t size, Message& out, std::string& error) {
  FrameDecoder d;
  d.feed(data, size);
  const FrameDecoder::Result r = d.next(out);
  if (r == FrameDecoder::Result::kError) {
    error = d.error();
    return false;
  }
  if (r == FrameDecoder::Result::kNeedMore) {
    error = "truncated frame: " + std::to_string(size) + " bytes";
    return false;
  }
  if (d.offset() != size) {
    error = "trailing bytes after the frame: " + std::to_string(size - d.offset());
    return false;
  }
  return true;
}

}  // namespace tessera::proto
