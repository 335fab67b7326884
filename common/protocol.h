// The wire protocol between tessera-client and the tile servers. Every
// message type is documented here; the bytes are pinned by tests/common.
//
// Transport: one TCP connection per tile server, opened by the server to the
// client's listening port. Both directions carry frames:
//
//   offset size field
//   0      4    magic    0x41525354, bytes "TSRA" on the wire
//   4      2    version  kProtocolVersion
//   6      2    type     MessageType
//   8      4    length   payload bytes that follow (excludes this header)
//   12     ...  payload  the message, layout per type below
//
// All integers and floats are little-endian; f64 is IEEE 754 binary64, f32
// binary32. A frame whose magic or version is wrong, whose type is unknown,
// whose length exceeds kMaxPayloadBytes or differs from what the type allows,
// or whose fields are invalid (e.g. a non-finite camera) is a protocol error:
// the receiver logs the reason and closes that one connection.
//
// Messages, server -> client:
//   kHello (1)      u32 tile, u32 tile_count, u32 tile_width_px, u32 tile_height_px,
//                   u32 thumb_width_px, u32 thumb_height_px             (24 bytes)
//                   First frame on every connection.
//   kFrameStats (2) u32 tile, u64 frame, u64 seq, u64 triangles, u32 chunks_drawn,
//                   u32 chunks_total, f32 sync_ms, f32 cull_ms, f32 draw_ms,
//                   f32 readback_ms, f32 barrier_ms, f32 frame_ms,
//                   then out-of-core figures (0 for an in-memory scene):
//                   u32 nodes_visible, u32 nodes_drawn, u32 stalls,
//                   u32 cache_hits, u32 cache_misses, u64 bytes_demand,
//                   u64 bytes_prefetch, u64 resident_bytes, f32 visibility_ms,
//                   f32 fetch_wait_ms, f32 cpu_ms,
//                   then i64 back_pixels, u32 back_pass, u32 late_draws,
//                   u32 refine, f32 lod_px                               (140 bytes)
//                   One per drawn frame. `frame` counts drawn frames, the same
//                   on every rank; `seq` is the camera drawn. While the camera
//                   rests the tiles draw it again, finer (refinement frames:
//                   the same seq, new frame numbers).
//   kThumbnail (3)  u32 tile, u64 frame, u64 seq, u16 width, u16 height,
//                   width*height*3 bytes RGB8, rows top to bottom   (24 + w*h*3)
//                   Sent when the link is free; dropped otherwise.
//   kSceneBounds (4) u32 tile, u64 triangles, f64 min[3], f64 max[3] (world metres)
//                                                                       (60 bytes)
//                   Sent by tile 0 only, right after its kHello on every
//                   connection: the axis-aligned box of the scene's triangles
//                   (common/camera_fit.h, triangleBounds(); a dataset's root
//                   box), from which the client fits its views, orbits and
//                   depth range. Every coordinate finite and within
//                   +-kMaxBoundsM, min <= max on each axis; triangles == 0 (an
//                   empty scene, or one the server cannot describe) with all
//                   six coordinates 0.
//   kTileProof (5)  u32 tile, u8 tile_nonce[32], u8 proof[32]           (68 bytes)
//                   Only with a shared secret (auth/shared_secret.h): the
//                   answer to kChallenge, before anything else but kHello.
// Version history: 1 (first); 2 adds the out-of-core figures to kFrameStats;
// 3 adds back_pixels and back_pass; 4 adds late_draws; 5 adds kSceneBounds;
// 6 adds refine and lod_px; 7 adds the tracked head to kCamera and the
// shared secret's handshake (kChallenge, kTileProof, kClientProof).
// Messages, client -> server (invariant 3: cameras and control only):
//   kWelcome (16)   u64 session, u32 tile_count                         (12 bytes)
//                   Reply to kHello. tile_count must match the server's wall;
//                   session in 1..2^63-1, larger for a later client.
//   kCamera (17)    u64 seq, u32 flags, f64 position[3], f64 orientation[4] (w,x,y,z),
//                   f64 fov_y_rad, f64 near_m, f64 far_m,
//                   f32 head_position[3], f32 head_orientation[3] (x,y,z) (116 bytes)
//                   seq in 1..2^63-1, increasing within a session.
//                   flags: kCameraCapture, kCameraHead. With kCameraHead the
//                   tracked head (HeadPose, in the wall file's frame): its
//                   position, within +-kMaxHeadM, and its orientation as a unit
//                   quaternion's x, y, z (w = sqrt(1 - x^2 - y^2 - z^2) >= 0,
//                   so x^2 + y^2 + z^2 <= 1); without it, all six are 0. The
//                   frame is 128 bytes, kMaxCameraFrameBytes.
//   kControl (18)   u32 command (ControlCommand), u64 argument          (12 bytes)
//   kChallenge (19) u8 client_nonce[32]                                 (32 bytes)
//                   With a shared secret: the reply to kHello, instead of
//                   kWelcome until the tile has proved it.
//   kClientProof (20) u8 proof[32]                                      (32 bytes)
//                   With a shared secret: the client's proof, right before
//                   kWelcome. A tile takes nothing else before it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/camera.h"
#include "common/mesh.h"  // Box3

namespace tessera::proto {

constexpr std::uint32_t kMagic = 0x41525354u;  // "TSRA" little-endian
constexpr std::uint16_t kProtocolVersion = 7;
constexpr std::size_t kHeaderBytes = 12;
constexpr std::uint32_t kMaxPayloadBytes = 64u << 20;
constexpr std::size_t kMaxCameraFrameBytes = 128;  // invariant 3
// Sessions and camera seqs are in 1..kMaxSequence-1 (they fit a signed
// 64-bit integer, as the servers' frame collective reduces them).
constexpr std::uint64_t kMaxSequence = 1ull << 63;
// Largest magnitude of a kSceneBounds coordinate: a camera path's limit
// (common/camera_path.h), so that a view of the box can be written as one.
constexpr double kMaxBoundsM = 1e12;

enum class MessageType : std::uint16_t {
  kHello = 1,
  kFrameStats = 2,
  kThumbnail = 3,
  kSceneBounds = 4,
  kTileProof = 5,
  kWelcome = 16,
  kCamera = 17,
  kControl = 18,
  kChallenge = 19,
  kClientProof = 20,
};

// Camera flags.
constexpr std::uint32_t kCameraCapture = 1u;  // write this frame's tiles and wall image
constexpr std::uint32_t kCameraHead = 2u;     // the message carries the tracked head
// Largest magnitude of a tracked head's coordinate, metres.
constexpr double kMaxHeadM = 1e4;

enum class ControlCommand : std::uint32_t {
  kQuit = 1,  // servers finish the frame in flight and exit
};

struct Hello {
  std::uint32_t tile = 0, tile_count = 0;
  std::uint32_t tile_width_px = 0, tile_height_px = 0;
  std::uint32_t thumb_width_px = 0, thumb_height_px = 0;
};

// FrameStats::back_pass.
enum BackPass : std::uint32_t {
  kBackPassNone = 0,     // back faces drawn or culled as asked, nothing measured
  kBackPassSlice = 1,    // counted in one slice of the geometry
  kBackPassCounted = 2,  // counted in everything drawn
  kBackPassDrawn = 3,    // drawn, over everything drawn, and counted
};

// FrameStats::refine, bits.
enum RefineBits : std::uint32_t {
  kRefineRest = 1u,   // drawn because the camera rested: the last camera again, finer
  kRefineExact = 2u,  // this tile's image is exact: the finest levels, conservative visibility, nothing missing
};

struct FrameStats {
  std::uint32_t tile = 0;
  std::uint64_t frame = 0, seq = 0, triangles = 0;
  std::uint32_t chunks_drawn = 0, chunks_total = 0;
  float sync_ms = 0, cull_ms = 0, draw_ms = 0, readback_ms = 0, barrier_ms = 0, frame_ms = 0;
  // Out-of-core rendering of a dataset (all 0 for an in-memory scene).
  std::uint32_t nodes_visible = 0;  // nodes the selection found visible (frustum, cone, occlusion)
  std::uint32_t nodes_drawn = 0;
  std::uint32_t stalls = 0;  // nodes wanted at a level that was not resident: drawn coarser or not at all
  std::uint32_t cache_hits = 0, cache_misses = 0;
  std::uint64_t bytes_demand = 0;    // read from disk for this frame's fetches
  std::uint64_t bytes_prefetch = 0;  // read from disk by prefetching
  std::uint64_t resident_bytes = 0;  // geometry cache, after the frame
  float visibility_ms = 0;           // choosing the nodes (culling, LOD, visibility tests)
  float fetch_wait_ms = 0;           // the render loop waiting for geometry
  float cpu_ms = 0;                  // CPU time of the whole server process during this frame (all threads)
  // Pixels where the frame's back pass found a back face nearest
  // (--back-faces auto, render/back_faces.h); -1: no back pass.
  std::int64_t back_pixels = -1;
  std::uint32_t back_pass = 0;  // BackPass: what that pass covered and did
  // Wanted levels that arrived while the frame waited and were drawn at its
  // end, after the rest (not stalls; 0 for an in-memory scene).
  std::uint32_t late_draws = 0;
  std::uint32_t refine = 0;  // RefineBits; 0: drawn for a camera that moved, not exact
  // The screen-space error bound the frame's levels of detail were chosen
  // with, pixels; 0: the finest levels (no levels of detail, or a scene in
  // memory).
  float lod_px = 0.0f;
};

struct Thumbnail {
  std::uint32_t tile = 0;
  std::uint64_t frame = 0, seq = 0;
  std::uint16_t width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width*height*3
};

struct SceneBounds {
  std::uint32_t tile = 0;
  std::uint64_t triangles = 0;
  glm::dvec3 min{0.0}, max{0.0};
};

// The kSceneBounds that describes `box` of a scene of `triangles` triangles
// (tile 0): the box itself, or the empty form (triangles 0, zeros) when the
// scene is empty or its box is beyond kMaxBoundsM.
SceneBounds sceneBoundsMessage(const Box3& box, std::uint64_t triangles);
// The box a kSceneBounds describes; empty (Box3::empty()) for the empty form.
Box3 boxOf(const SceneBounds& bounds);

struct Welcome {
  std::uint64_t session = 0;
  std::uint32_t tile_count = 0;
};

struct CameraMsg {
  std::uint64_t seq = 0;
  std::uint32_t flags = 0;  // kCameraCapture; kCameraHead is set by encode() when `head` is
  Camera camera;
  std::optional<HeadPose> head;  // the tracked viewer's head, in f32 on the wire
};

struct Control {
  ControlCommand command = ControlCommand::kQuit;
  std::uint64_t argument = 0;
};

// The shared secret's handshake (auth/shared_secret.h); the bytes as they are.
struct Challenge {
  std::array<std::uint8_t, 32> client_nonce{};
};
struct TileProof {
  std::uint32_t tile = 0;
  std::array<std::uint8_t, 32> tile_nonce{};
  std::array<std::uint8_t, 32> proof{};
};
struct ClientProof {
  std::array<std::uint8_t, 32> proof{};
};

using Message = std::variant<Hello, FrameStats, Thumbnail, Welcome, CameraMsg, Control, SceneBounds, Challenge,
                             TileProof, ClientProof>;

// One complete frame, header included.
std::vector<std::uint8_t> encode(const Message& message);

// Incremental decoder for one connection's byte stream. Feed bytes as they
// arrive, then call next() until it returns kNeedMore. After kError the
// stream is unusable: close the connection. Buffers at most one frame.
class FrameDecoder {
 public:
  enum class Result { kNeedMore, kMessage, kError };

  void feed(const std::uint8_t* data, std::size_t size);
  Result next(Message& out);
  // Why the last kError happened, e.g. "bad magic 0x12345678 at stream offset 0".
  const std::string& error() const { return error_; }
  // Bytes consumed from the stream so far (the offset of the next frame).
  std::uint64_t offset() const { return offset_; }

 private:
  Result fail(std::string why);

  std::vector<std::uint8_t> buffer_;
  std::size_t read_pos_ = 0;
  std::uint64_t offset_ = 0;
  std::string error_;
  bool failed_ = false;
};

// Decodes exactly one whole frame (header + payload). Returns false and sets
// `error` for anything but a single valid frame.
bool decodeFrame(const std::uint8_t* data, std::size_t size, Message& out, std::string& error);

const char* messageTypeName(MessageType type);
// The type `message` is sent as.
MessageType typeOfMessage(const Message& message);

}  // namespace tessera::proto
