// Wire protocol: every message round-trips, stored bytes pin the format, and
// truncated frames, bad magic, wrong versions, unknown types and lying
// lengths are refused with a reason.
#include <cstring>

#include <gtest/gtest.h>

#include "common/protocol.h"

namespace tessera::proto {
namespace {

std::string hex(const std::vector<std::uint8_t>& bytes) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (std::uint8_t b : bytes) s += {d[b >> 4], d[b & 15]};
  return s;
}

Message roundTrip(const Message& m) {
  const std::vector<std::uint8_t> bytes = encode(m);
  Message out;
  std::string error;
  EXPECT_TRUE(decodeFrame(bytes.data(), bytes.size(), out, error)) << error;
  EXPECT_EQ(out.index(), m.index());
  return out;
}

CameraMsg sampleCamera() {
  CameraMsg c;
  c.seq = 42;
  c.flags = kCameraCapture;
  c.camera.position = {1.5, -2.0, 1e7};
  c.camera.orientation = glm::dquat(0.5, 0.5, 0.5, 0.5);
  c.camera.fov_y_rad = 1.0;
  c.camera.near_m = 0.25;
  c.camera.far_m = 1000.0;
  return c;
}

TEST(Protocol, EveryMessageRoundTrips) {
  Hello h{3, 4, 1280, 1024, 160, 128};
  auto h2 = std::get<Hello>(roundTrip(h));
  EXPECT_EQ(h2.tile, 3u);
  EXPECT_EQ(h2.thumb_height_px, 128u);

  // Every one of the 28 statistics fields, each with a value of its own
  // (none the default, no two alike, 64-bit ones past 32 bits), so that a
  // field the decoder drops, or two it swaps, shows.
  FrameStats s;
  s.tile = 1, s.frame = 0x100000007ull, s.seq = 0x200000009ull, s.triangles = 123456789012ull;
  s.chunks_drawn = 5, s.chunks_total = 10;
  s.sync_ms = 0.5f, s.cull_ms = 0.25f, s.draw_ms = 12.0f, s.readback_ms = 0.75f, s.barrier_ms = 0.04f,
  s.frame_ms = 20.0f;
  s.nodes_visible = 11, s.nodes_drawn = 12, s.stalls = 13, s.cache_hits = 14, s.cache_misses = 15;
  s.bytes_demand = 0x300000016ull, s.bytes_prefetch = 0x400000017ull, s.resident_bytes = 0x500000018ull;
  s.visibility_ms = 1.5f, s.fetch_wait_ms = 2.5f, s.cpu_ms = 3.5f;
  s.back_pixels = 0x600000019ll, s.back_pass = kBackPassDrawn, s.late_draws = 26;
  s.refine = kRefineRest | kRefineExact, s.lod_px = 27.5f;
  const auto s2 = std::get<FrameStats>(roundTrip(s));
  EXPECT_EQ(s2.tile, s.tile);
  EXPECT_EQ(s2.frame, s.frame);
  EXPECT_EQ(s2.seq, s.seq);
  EXPECT_EQ(s2.triangles, s.triangles);
  EXPECT_EQ(s2.chunks_drawn, s.chunks_drawn);
  EXPECT_EQ(s2.chunks_total, s.chunks_total);
  EXPECT_EQ(s2.sync_ms, s.sync_ms);
  EXPECT_EQ(s2.cull_ms, s.cull_ms);
  EXPECT_EQ(s2.draw_ms, s.draw_ms);
  EXPECT_EQ(s2.readback_ms, s.readback_ms);
  EXPECT_EQ(s2.barrier_ms, s.barrier_ms);
  EXPECT_EQ(s2.frame_ms, s.frame_ms);
  EXPECT_EQ(s2.nodes_visible, s.nodes_visible);
  EXPECT_EQ(s2.nodes_drawn, s.nodes_drawn);
  EXPECT_EQ(s2.stalls, s.stalls);
  EXPECT_EQ(s2.cache_hits, s.cache_hits);
  EXPECT_EQ(s2.cache_misses, s.cache_misses);
  EXPECT_EQ(s2.bytes_demand, s.bytes_demand);
  EXPECT_EQ(s2.bytes_prefetch, s.bytes_prefetch);
  EXPECT_EQ(s2.resident_bytes, s.resident_bytes);
  EXPECT_EQ(s2.visibility_ms, s.visibility_ms);
  EXPECT_EQ(s2.fetch_wait_ms, s.fetch_wait_ms);
  EXPECT_EQ(s2.cpu_ms, s.cpu_ms);
  EXPECT_EQ(s2.back_pixels, s.back_pixels);
  EXPECT_EQ(s2.back_pass, s.back_pass);
  EXPECT_EQ(s2.late_draws, s.late_draws);
  EXPECT_EQ(s2.refine, s.refine);
  EXPECT_EQ(s2.lod_px, s.lod_px);
  // And nothing else: the decoded message encodes to the same bytes.
  EXPECT_EQ(hex(encode(s2)), hex(encode(s)));

  Thumbnail t;
  t.tile = 2, t.frame = 1, t.seq = 2, t.width = 3, t.height = 2;
  t.rgb = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
  EXPECT_EQ(std::get<Thumbnail>(roundTrip(t)).rgb, t.rgb);

  Welcome w{0x0123456789abcdefull, 4};
  EXPECT_EQ(std::get<Welcome>(roundTrip(w)).session, w.session);

  const CameraMsg c = sampleCamera();
  const CameraMsg c2 = std::get<CameraMsg>(roundTrip(c));
  EXPECT_EQ(c2.seq, 42u);
  EXPECT_EQ(c2.camera.position.z, 1e7);
  EXPECT_EQ(c2.camera.orientation.w, 0.5);
  EXPECT_EQ(c2.camera.far_m, 1000.0);

  Control k{ControlCommand::kQuit, 17};
  EXPECT_EQ(std::get<Control>(roundTrip(k)).argument, 17u);
}

TEST(Protocol, CameraMessageFitsInvariant3) {
  EXPECT_LE(encode(sampleCamera()).size(), kMaxCameraFrameBytes);
  EXPECT_EQ(encode(sampleCamera()).size(), 128u);
  CameraMsg tracked = sampleCamera();
  tracked.head = HeadPose{};
  EXPECT_EQ(encode(tracked).size(), kMaxCameraFrameBytes);
}

// These bytes are the format. A change here is a protocol change: bump
// kProtocolVersion.
TEST(Protocol, StoredBytesPinTheFormat) {
  EXPECT_EQ(hex(encode(Hello{3, 4, 1280, 1024, 160, 128})),
            "545352410700010018000000"  // "TSRA", version 6, type 1, length 24
            "03000000040000000005000000040000a000000080000000");
  EXPECT_EQ(hex(encode(Welcome{0x0123456789abcdefull, 4})),
            "54535241070010000c000000"
            "efcdab896745230104000000");
  EXPECT_EQ(hex(encode(Control{ControlCommand::kQuit, 17})),
            "54535241070012000c000000"
            "010000001100000000000000");
  FrameStats s;
  s.tile = 1, s.frame = 2, s.seq = 3, s.triangles = 4, s.chunks_drawn = 5, s.chunks_total = 6;
  s.sync_ms = 0.5f, s.cull_ms = 1.0f, s.draw_ms = 2.0f, s.readback_ms = 4.0f, s.barrier_ms = 8.0f, s.frame_ms = 16.0f;
  s.nodes_visible = 7, s.nodes_drawn = 8, s.stalls = 9, s.cache_hits = 10, s.cache_misses = 11;
  s.bytes_demand = 12, s.bytes_prefetch = 13, s.resident_bytes = 14;
  s.visibility_ms = 32.0f, s.fetch_wait_ms = 64.0f, s.cpu_ms = 0.25f;
  s.back_pixels = 15, s.back_pass = kBackPassSlice, s.late_draws = 16;
  s.refine = kRefineRest, s.lod_px = 0.5f;
  EXPECT_EQ(hex(encode(s)),
            "5453524107000200"
            "8c000000"  // type 2, length 140
            "01000000"
            "0200000000000000"
            "0300000000000000"
            "0400000000000000"
            "05000000"
            "06000000"
            "0000003f"
            "0000803f"
            "00000040"
            "00008040"
            "00000041"
            "00008041"
            "07000000"
            "08000000"
            "09000000"
            "0a000000"
            "0b000000"
            "0c00000000000000"
            "0d00000000000000"
            "0e00000000000000"
            "00000042"
            "00008042"
            "0000803e"
            "0f00000000000000"
            "01000000"
            "10000000"
            "01000000"
            "0000003f");
  Thumbnail t;
  t.tile = 1, t.frame = 2, t.seq = 3, t.width = 2, t.height = 1, t.rgb = {10, 20, 30, 40, 50, 60};
  EXPECT_EQ(hex(encode(t)),
            "5453524107000300"
            "1e000000"  // type 3, length 24 + 6
            "01000000"
            "0200000000000000"
            "0300000000000000"
            "0200"
            "0100"
            "0a141e28323c");
  EXPECT_EQ(hex(encode(sampleCamera())),
            "5453524107001100"
            "74000000"
            "2a00000000000000"
            "01000000"
            "000000000000f83f"
            "00000000000000c0"
            "00000000d0126341"
            "000000000000e03f"
            "000000000000e03f"
            "000000000000e03f"
            "000000000000e03f"
            "000000000000f03f"
            "000000000000d03f"
            "0000000000408f40"
            "000000000000000000000000"  // no head: six f32 zeros
            "000000000000000000000000");
}

std::vector<std::uint8_t> withHeader(std::uint32_t magic, std::uint16_t version, std::uint16_t type,
                                     std::uint32_t length, std::size_t payload_bytes) {
  std::vector<std::uint8_t> b(kHeaderBytes + payload_bytes, 0);
  std::memcpy(b.data(), &magic, 4);
  std::memcpy(b.data() + 4, &version, 2);
  std::memcpy(b.data() + 6, &type, 2);
  std::memcpy(b.data() + 8, &length, 4);
  return b;
}

std::string refusal(const std::vector<std::uint8_t>& bytes) {
  FrameDecoder d;
  d.feed(bytes.data(), bytes.size());
  Message m;
  const auto r = d.next(m);
  if (r == FrameDecoder::Result::kError) return d.error();
  return r == FrameDecoder::Result::kNeedMore ? "(need more)" : "(accepted)";
}

TEST(Protocol, RefusesBadMagicAtOnce) {
  // Four bytes are enough to refuse: the decoder does not wait for a header.
  const std::vector<std::uint8_t> garbage = {'G', 'E', 'T', ' '};
  EXPECT_NE(refusal(garbage).find("bad magic 0x20544547 at stream offset 0"), std::string::npos);
}

TEST(Protocol, RefusesWrongVersion) {
  EXPECT_NE(refusal(withHeader(kMagic, 1, 17, 116, 116)).find("protocol version 1"), std::string::npos);
}

TEST(Protocol, RefusesUnknownType) {
  EXPECT_NE(refusal(withHeader(kMagic, kProtocolVersion, 99, 0, 0)).find("unknown message type 99"), std::string::npos);
}

TEST(Protocol, RefusesLyingLengths) {
  // A camera is exactly 116 bytes; a length that says otherwise is refused
  // before any payload is read.
  EXPECT_NE(refusal(withHeader(kMagic, kProtocolVersion, 17, 92, 92))
                .find("camera payload must be 116 bytes, length field says 92"),
            std::string::npos);
  EXPECT_NE(refusal(withHeader(kMagic, kProtocolVersion, 17, 0xfffffff0u, 0)).find("exceeds the limit"),
            std::string::npos);
  // A thumbnail whose pixel count disagrees with its width and height.
  Thumbnail t;
  t.width = 4, t.height = 4, t.rgb.assign(10, 0);
  EXPECT_NE(refusal(encode(t)).find("needs 48 pixel bytes, frame carries 10"), std::string::npos);
}

TEST(Protocol, TruncatedFramesWaitThenFailWhole) {
  const std::vector<std::uint8_t> full = encode(sampleCamera());
  for (std::size_t n = 0; n < full.size(); ++n) {
    Message m;
    std::string error;
    EXPECT_FALSE(decodeFrame(full.data(), n, m, error));
    if (n >= 4) {
      EXPECT_NE(error.find("truncated"), std::string::npos) << n << ": " << error;
    }
  }
}

TEST(Protocol, RefusesInvalidCameraValues) {
  CameraMsg c = sampleCamera();
  c.camera.position.x = std::nan("");
  EXPECT_NE(refusal(encode(c)).find("non-finite position"), std::string::npos);
  c = sampleCamera();
  c.camera.near_m = -1;
  EXPECT_NE(refusal(encode(c)).find("0 < near_m < far_m"), std::string::npos);
  c = sampleCamera();
  c.flags = 0x80;
  EXPECT_NE(refusal(encode(c)).find("unknown flags 0x00000080"), std::string::npos);
}

TEST(Protocol, TheTrackedHeadTravelsInSinglePrecision) {
  CameraMsg c = sampleCamera();
  EXPECT_FALSE(std::get<CameraMsg>(roundTrip(c)).head.has_value());
  HeadPose head;
  head.position = {0.25, 1.625, 2.0};  // exact in f32
  // A head turned 30 degrees to the left, written with w < 0: the same rotation.
  head.orientation = -glm::angleAxis(glm::radians(30.0), glm::dvec3(0.0, 1.0, 0.0));
  c.head = head;
  const CameraMsg back = std::get<CameraMsg>(roundTrip(c));
  ASSERT_TRUE(back.head.has_value());
  EXPECT_EQ(back.flags, kCameraCapture | kCameraHead);
  EXPECT_EQ(back.head->position, head.position);
  const glm::dvec3 right = back.head->orientation * glm::dvec3(1.0, 0.0, 0.0);
  const glm::dvec3 expected = head.orientation * glm::dvec3(1.0, 0.0, 0.0);
  EXPECT_NEAR(glm::distance(right, expected), 0.0, 1e-7);
  EXPECT_GE(back.head->orientation.w, 0.0);

  // Refused: a head beyond +-1e4 m, a non-finite one, head fields without the flag.
  c.head->position.x = 2e4;
  EXPECT_NE(refusal(encode(c)).find("has a head outside +-1e4 m"), std::string::npos);
  c.head->position.x = std::nan("");
  EXPECT_NE(refusal(encode(c)).find("has a head outside"), std::string::npos);
  std::vector<std::uint8_t> bytes = encode(sampleCamera());
  bytes[kHeaderBytes + 92] = 0x3f;  // head_position[0] without kCameraHead
  EXPECT_NE(refusal(bytes).find("has head fields without kCameraHead"), std::string::npos);
}

TEST(Protocol, RefusesSequencesOutsideTheReducibleRange) {
  CameraMsg c = sampleCamera();
  c.seq = 0;
  EXPECT_NE(refusal(encode(c)).find("camera seq 0 is outside 1..2^63-1"), std::string::npos);
  c.seq = 1ull << 63;
  EXPECT_NE(refusal(encode(c)).find("is outside 1..2^63-1"), std::string::npos);
  EXPECT_NE(refusal(encode(Welcome{0, 4})).find("welcome session 0"), std::string::npos);
}

// Untrusted bytes: random mutations of valid frames, fed in random chunks,
// either decode or stop with an error; nothing crashes or over-reads (run
// under the sanitizer build to see the latter).
TEST(Protocol, MutatedStreamsNeverCrash) {
  std::vector<std::vector<std::uint8_t>> samples = {encode(sampleCamera()), encode(Hello{1, 4, 64, 32, 8, 4}),
                                                    encode(Welcome{5, 4}), encode(Control{ControlCommand::kQuit, 1})};
  Thumbnail t;
  t.width = 3, t.height = 2, t.rgb.assign(18, 7);
  samples.push_back(encode(t));
  std::uint64_t state = 0x9e3779b97f4a7c15ull;
  auto next = [&] {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return state;
  };
  int errors = 0, messages = 0;
  for (int round = 0; round < 5000; ++round) {
    std::vector<std::uint8_t> stream;
    for (int i = 0; i < 3; ++i) {
      const auto& s = samples[next() % samples.size()];
      stream.insert(stream.end(), s.begin(), s.end());
    }
    for (int m = 0, n = 1 + static_cast<int>(next() % 4); m < n; ++m) {
      stream[next() % stream.size()] = static_cast<std::uint8_t>(next());
    }
    FrameDecoder d;
    std::size_t pos = 0;
    bool failed = false;
    while (pos < stream.size() && !failed) {
      const std::size_t chunk = std::min<std::size_t>(stream.size() - pos, 1 + next() % 40);
      d.feed(stream.data() + pos, chunk);
      pos += chunk;
      Message m;
      for (;;) {
        const auto r = d.next(m);
        if (r == FrameDecoder::Result::kMessage) {
          ++messages;
          continue;
        }
        if (r == FrameDecoder::Result::kError) {
          EXPECT_FALSE(d.error().empty());
          failed = true;
          ++errors;
        }
        break;
      }
    }
  }
  EXPECT_GT(errors, 1000);
  EXPECT_GT(messages, 1000);
}

TEST(Protocol, DecoderSplitsAStreamFedByteByByte) {
  std::vector<std::uint8_t> stream;
  for (std::uint64_t i = 1; i <= 3; ++i) {
    CameraMsg c = sampleCamera();
    c.seq = i;
    const auto f = encode(c);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  FrameDecoder d;
  std::vector<std::uint64_t> seqs;
  for (std::uint8_t b : stream) {
    d.feed(&b, 1);
    Message m;
    while (d.next(m) == FrameDecoder::Result::kMessage) seqs.push_back(std::get<CameraMsg>(m).seq);
  }
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{1, 2, 3}));
  EXPECT_EQ(d.offset(), stream.size());
}

TEST(Protocol, ErrorIsFinal) {
  FrameDecoder d;
  const std::vector<std::uint8_t> garbage = {1, 2, 3, 4};
  d.feed(garbage.data(), garbage.size());
  Message m;
  EXPECT_EQ(d.next(m), FrameDecoder::Result::kError);
  const auto good = encode(sampleCamera());
  d.feed(good.data(), good.size());
  EXPECT_EQ(d.next(m), FrameDecoder::Result::kError);
}

// ---- kSceneBounds (version 5): tile 0 tells the client the scene's box.

SceneBounds sampleBounds() {
  SceneBounds b;
  b.tile = 0, b.triangles = 3;
  b.min = {-1.0, -2.0, 0.5}, b.max = {1.0, 2.0, 4.0};
  return b;
}

TEST(Protocol, SceneBoundsRoundTrip) {
  SceneBounds b = sampleBounds();
  b.min = {1e7 - 0.05, -0.125, 1e-300}, b.max = {1e7 + 0.05, 0.0, 1e12};
  const SceneBounds b2 = std::get<SceneBounds>(roundTrip(b));
  EXPECT_EQ(b2.tile, 0u);
  EXPECT_EQ(b2.triangles, 3u);
  EXPECT_EQ(b2.min, b.min);
  EXPECT_EQ(b2.max, b.max);
  const SceneBounds none = std::get<SceneBounds>(roundTrip(SceneBounds{}));
  EXPECT_EQ(none.triangles, 0u);
  EXPECT_TRUE(boxOf(none).empty());
}

// These bytes are the format of the message (see StoredBytesPinTheFormat).
TEST(Protocol, StoredBytesPinSceneBounds) {
  EXPECT_EQ(hex(encode(sampleBounds())),
            "5453524107000400"
            "3c000000"  // version 6, type 4, length 60
            "00000000"
            "0300000000000000"
            "000000000000f0bf"
            "00000000000000c0"
            "000000000000e03f"
            "000000000000f03f"
            "0000000000000040"
            "0000000000001040");
}

TEST(Protocol, RefusesLyingSceneBoundsLengths) {
  for (std::uint32_t length : {0u, 59u, 61u, 68u}) {
    EXPECT_NE(refusal(withHeader(kMagic, kProtocolVersion, 4, length, length))
                  .find("scene-bounds payload must be 60 bytes, length field says " + std::to_string(length)),
              std::string::npos)
        << length;
  }
  // The right length with a payload still to come waits for it.
  EXPECT_EQ(refusal(withHeader(kMagic, kProtocolVersion, 4, 60, 20)), "(need more)");
}

TEST(Protocol, RefusesInvalidSceneBounds) {
  SceneBounds b = sampleBounds();
  b.max.y = std::nan("");
  EXPECT_NE(refusal(encode(b)).find("not finite or beyond +-1e12 m"), std::string::npos);
  b = sampleBounds();
  b.min.z = -2e12;
  EXPECT_NE(refusal(encode(b)).find("not finite or beyond +-1e12 m"), std::string::npos);
  b = sampleBounds();
  b.min.x = 1.5;  // above max.x
  EXPECT_NE(refusal(encode(b)).find("min > max on an axis"), std::string::npos);
  b = sampleBounds();
  b.triangles = 0;
  EXPECT_NE(refusal(encode(b)).find("of 0 triangles must have all six coordinates 0"), std::string::npos);
  b = sampleBounds();
  b.min = b.max;  // one point is a box
  EXPECT_EQ(refusal(encode(b)), "(accepted)");
}

TEST(Protocol, SceneBoundsMessageOfABox) {
  Box3 box;
  box.extend({-1.0, -2.0, 0.5});
  box.extend({1.0, 2.0, 4.0});
  const SceneBounds b = sceneBoundsMessage(box, 3);
  EXPECT_EQ(hex(encode(b)), hex(encode(sampleBounds())));
  EXPECT_EQ(boxOf(b).min, box.min);
  EXPECT_EQ(boxOf(b).max, box.max);
  // No triangles, an empty box, or one beyond the limit: the empty form.
  EXPECT_EQ(sceneBoundsMessage(box, 0).triangles, 0u);
  EXPECT_EQ(sceneBoundsMessage(Box3{}, 5).triangles, 0u);
  box.extend({0.0, 0.0, 3e12});
  const SceneBounds huge = sceneBoundsMessage(box, 3);
  EXPECT_EQ(huge.triangles, 0u);
  EXPECT_EQ(refusal(encode(huge)), "(accepted)");
}

TEST(Protocol, MutatedBoundsStreamsNeverCrash) {
  const std::vector<std::uint8_t> hello = encode(Hello{0, 4, 64, 32, 8, 4}), bounds = encode(sampleBounds());
  std::uint64_t state = 0x2545f4914f6cdd1dull;
  auto next = [&] {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return state;
  };
  int errors = 0, accepted = 0;
  for (int round = 0; round < 5000; ++round) {
    std::vector<std::uint8_t> stream = hello;
    stream.insert(stream.end(), bounds.begin(), bounds.end());
    // Mutate only the bounds frame: its header, tile, count or coordinates.
    stream[hello.size() + next() % bounds.size()] = static_cast<std::uint8_t>(next());
    FrameDecoder d;
    d.feed(stream.data(), stream.size());
    Message m;
    ASSERT_EQ(d.next(m), FrameDecoder::Result::kMessage);
    const auto r = d.next(m);
    if (r == FrameDecoder::Result::kError) {
      EXPECT_FALSE(d.error().empty());
      ++errors;
    } else if (r == FrameDecoder::Result::kMessage) {
      if (const auto* b = std::get_if<SceneBounds>(&m)) {
        for (int a = 0; a < 3; ++a) {
          EXPECT_TRUE(std::isfinite(b->min[a]) && std::isfinite(b->max[a]));
          if (b->triangles > 0) {
            EXPECT_LE(b->min[a], b->max[a]);
          }
        }
      }
      ++accepted;
    }
  }
  EXPECT_GT(errors, 100);
  EXPECT_GT(accepted, 100);
}

}  // namespace
}  // namespace tessera::proto
