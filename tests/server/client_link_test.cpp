// The server's ClientLink against the client's TileHub over real loopback
// sockets: both ends are the production code, each with its own Asio thread,
// so this is also what scripts/tsan.sh runs for the network code. Cameras
// reach the link, statistics and thumbnails reach the hub; a new client
// session is found after the old client goes away and hears only of its own
// frames; a reconnection to the same session repeats the last statistics;
// quit reaches the link; stopping a link that never connected returns (and,
// under LeakSanitizer, frees everything).
#include "server/client_link.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include <gtest/gtest.h>

#include "client/tile_hub.h"
#include "common/camera.h"
#include "common/protocol.h"
#include "common/wall.h"
#include "server/no_capture.h"
#include "tests/client/hub_test_util.h"
#include "tests/client/test_walls.h"
#include "tests/common/test_dir.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;
using client::HubEvent;
using client::TileHub;

constexpr auto kTimeout = 10s;

// Links announce 16x8 px thumbnails of the 64x32 px tiles of
// client::test::wall2x1().
proto::Hello hello(std::uint32_t tile) {
  proto::Hello h;
  h.tile = tile;
  h.tile_count = 2;
  h.tile_width_px = 64;
  h.tile_height_px = 32;
  h.thumb_width_px = 16;
  h.thumb_height_px = 8;
  return h;
}

proto::CameraMsg camera(std::uint64_t seq, std::uint32_t flags = 0) {
  proto::CameraMsg c;
  c.seq = seq;
  c.flags = flags;
  c.camera = lookAt({1.0, 2.0, static_cast<double>(seq)}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.9);
  return c;
}

proto::FrameStats stats(std::uint64_t frame, std::uint64_t seq) {
  proto::FrameStats s;
  s.tile = 0;
  s.frame = frame;
  s.seq = seq;
  s.frame_ms = 20.0f;
  return s;
}

// Polls `done` every 5 ms until it holds or kTimeout passes.
bool eventually(const std::function<bool()>& done) {
  const auto deadline = std::chrono::steady_clock::now() + kTimeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

// The next event of `kind` for tile 0 (the others are skipped), or an event
// with tile -1 after kTimeout.
HubEvent waitFor(TileHub& hub, HubEvent::Kind kind) { return client::test::waitForEvent(hub, kind, 0, kTimeout); }

// Waits for tile 0's statistics of `frame` (earlier frames are skipped).
bool statsArrive(TileHub& hub, std::uint64_t frame) {
  const HubEvent event = client::test::waitForEvent(
      hub,
      [frame](const HubEvent& e) {
        return e.kind == HubEvent::Kind::kFrameStats && e.tile == 0 && e.stats.frame == frame;
      },
      kTimeout);
  return event.tile == 0;
}

// A hub on a free loopback port, or on `port` (a restarted client).
std::unique_ptr<TileHub> startHub(std::uint64_t session, std::uint16_t port = 0) {
  auto hub = std::make_unique<TileHub>(client::test::wall2x1(), session);
  std::string error;
  EXPECT_TRUE(hub->start("127.0.0.1", port, error)) << error;
  return hub;
}

// Waits until `link` is connected and welcomed into `session`.
bool welcomed(const ClientLink& link, std::uint64_t session) {
  return eventually([&] {
    const LinkState s = link.state();
    return s.connected && s.session == session;
  });
}

TEST(ClientLink, CamerasArriveStatisticsAndThumbnailsGoBack) {
  constexpr std::uint64_t kSession = 1001;
  auto hub = startHub(kSession);
  ClientLink link("127.0.0.1", hub->port(), hello(0));
  link.start();
  const HubEvent connected = waitFor(*hub, HubEvent::Kind::kTileConnected);
  ASSERT_EQ(connected.tile, 0);
  EXPECT_EQ(connected.hello.thumb_width_px, 16u);
  ASSERT_TRUE(welcomed(link, kSession));

  // One at a time: a camera still queued when the next is sent gives way to
  // it (client/write_queue.h), and the link's history is what is tested.
  for (std::uint64_t seq = 1; seq <= 3; ++seq) {
    hub->sendCamera(camera(seq));
    ASSERT_TRUE(eventually([&] { return link.state().latest_seq == seq; })) << "camera " << seq;
  }
  hub->sendCamera(camera(4, proto::kCameraCapture));
  ASSERT_TRUE(eventually([&] { return link.state().latest_seq == 4; }));
  proto::CameraMsg got;
  ASSERT_TRUE(link.camera(kSession, 2, got));
  EXPECT_EQ(got.camera.position, camera(2).camera.position);
  EXPECT_FALSE(link.camera(kSession + 1, 2, got)) << "a camera of another session";
  EXPECT_FALSE(link.camera(kSession, 5, got)) << "a camera never sent";
  EXPECT_EQ(link.firstCaptureAfter(kSession, 0), 4u);
  EXPECT_EQ(link.firstCaptureAfter(kSession, 4), kNoCapture);

  link.sendStats(stats(0, 4), kSession);
  const HubEvent report = waitFor(*hub, HubEvent::Kind::kFrameStats);
  ASSERT_EQ(report.tile, 0);
  EXPECT_EQ(report.stats.seq, 4u);
  EXPECT_FLOAT_EQ(report.stats.frame_ms, 20.0f);

  // A 64x32 tile, left half black and right half white, downsampled by 4 on
  // the link's thread into the announced 16x8 thumbnail.
  RgbImage tile(64, 32, 0);
  for (int y = 0; y < 32; ++y) {
    for (int x = 32; x < 64; ++x) {
      for (int c = 0; c < 3; ++c) tile.row(y)[x * 3 + c] = 255;
    }
  }
  ASSERT_TRUE(link.thumbnailWanted());
  link.offerThumbnail(std::move(tile), 4, 0, 4, kSession);
  const HubEvent thumb = waitFor(*hub, HubEvent::Kind::kThumbnail);
  ASSERT_EQ(thumb.tile, 0);
  ASSERT_EQ(thumb.thumbnail.width, 16);
  ASSERT_EQ(thumb.thumbnail.height, 8);
  EXPECT_EQ(thumb.thumbnail.rgb[0], 0);
  EXPECT_EQ(thumb.thumbnail.rgb[(8 * 16 - 1) * 3], 255);
  EXPECT_EQ(thumb.thumbnail.seq, 4u);
  EXPECT_EQ(link.thumbnailsSent(), 1u);
  link.stop();
}

TEST(ClientLink, ARestartedClientIsFoundAndHearsOnlyOfItsOwnFrames) {
  constexpr std::uint64_t kFirst = 2001, kSecond = 2002;
  auto hub = startHub(kFirst);
  const std::uint16_t port = hub->port();
  ClientLink link("127.0.0.1", port, hello(0));
  link.start();
  ASSERT_TRUE(welcomed(link, kFirst));
  hub->sendCamera(camera(7));
  ASSERT_TRUE(eventually([&] { return link.state().latest_seq == 7; }));

  hub.reset();  // the client exits
  ASSERT_TRUE(eventually([&] { return !link.state().connected; }));
  auto restarted = startHub(kSecond, port);
  ASSERT_TRUE(welcomed(link, kSecond)) << "the link did not find the client started on the same port";
  proto::CameraMsg got;
  EXPECT_FALSE(link.camera(kFirst, 7, got)) << "the old session's cameras are gone";
  EXPECT_EQ(link.state().latest_seq, 0u);

  // A frame drawn for the old session is not reported to the new client; one
  // of its own is.
  link.sendStats(stats(10, 7), kFirst);
  restarted->sendCamera(camera(1));
  ASSERT_TRUE(eventually([&] { return link.state().latest_seq == 1; }));
  link.sendStats(stats(11, 1), kSecond);
  const HubEvent report = waitFor(*restarted, HubEvent::Kind::kFrameStats);
  ASSERT_EQ(report.tile, 0);
  EXPECT_EQ(report.stats.frame, 11u) << "the first report the new client hears is its own frame";
  link.stop();
}

TEST(ClientLink, AReconnectionToTheSameSessionRepeatsTheLastStatistics) {
  constexpr std::uint64_t kSession = 3001;
  auto hub = startHub(kSession);
  const std::uint16_t port = hub->port();
  ClientLink link("127.0.0.1", port, hello(0));
  link.start();
  ASSERT_TRUE(welcomed(link, kSession));
  link.sendStats(stats(41, 0), kSession);
  link.sendStats(stats(42, 0), kSession);
  ASSERT_TRUE(statsArrive(*hub, 42));

  // The connection breaks and the same client session takes the link again
  // (a socket reset, not a new client): the last report is sent once more,
  // unasked, since the one of a frame drawn meanwhile could have been lost.
  hub.reset();
  ASSERT_TRUE(eventually([&] { return !link.state().connected; }));
  auto again = startHub(kSession, port);
  ASSERT_TRUE(welcomed(link, kSession));
  const HubEvent repeated = waitFor(*again, HubEvent::Kind::kFrameStats);
  ASSERT_EQ(repeated.tile, 0) << "no statistics after the reconnection";
  EXPECT_EQ(repeated.stats.frame, 42u);
  link.stop();
}

TEST(ClientLink, QuitReachesTheLink) {
  constexpr std::uint64_t kSession = 4001;
  auto hub = startHub(kSession);
  ClientLink link("127.0.0.1", hub->port(), hello(0));
  link.start();
  ASSERT_TRUE(welcomed(link, kSession));
  EXPECT_FALSE(link.state().quit);
  hub->sendControl(proto::Control{proto::ControlCommand::kQuit, 0});
  EXPECT_TRUE(eventually([&] { return link.state().quit; }));
  link.stop();
}

TEST(ClientLink, StopsWhileNoClientListens) {
  // A port that was free a moment ago: the link retries every 200 ms.
  std::uint16_t port = 0;
  {
    auto hub = startHub(5001);
    port = hub->port();
  }
  ClientLink link("127.0.0.1", port, hello(0));
  link.start();
  std::this_thread::sleep_for(300ms);
  EXPECT_FALSE(link.state().connected);
  link.stop(0);
  link.stop(0);  // a second stop does nothing
}

TEST(ClientLink, TileZerosSceneBoundsFollowItsHelloOnEveryConnection) {
  constexpr std::uint64_t kFirst = 6001, kSecond = 6002;
  auto hub = startHub(kFirst);
  const std::uint16_t port = hub->port();
  Box3 box;
  box.extend({1e7 - 0.05, 2.0, -3.0});
  box.extend({1e7 + 0.05, 2.1, -2.9});
  ClientLink link("127.0.0.1", port, hello(0));
  link.announceSceneBounds(proto::sceneBoundsMessage(box, 69451));
  link.start();
  const HubEvent bounds = waitFor(*hub, HubEvent::Kind::kSceneBounds);
  ASSERT_EQ(bounds.tile, 0);
  EXPECT_EQ(bounds.bounds.triangles, 69451u);
  EXPECT_EQ(bounds.bounds.min, box.min);
  EXPECT_EQ(bounds.bounds.max, box.max);
  ASSERT_TRUE(welcomed(link, kFirst));

  // A restarted client hears them too, before any camera.
  hub.reset();
  ASSERT_TRUE(eventually([&] { return !link.state().connected; }));
  auto restarted = startHub(kSecond, port);
  const HubEvent again = waitFor(*restarted, HubEvent::Kind::kSceneBounds);
  ASSERT_EQ(again.tile, 0);
  EXPECT_EQ(again.bounds.max, box.max);
  link.stop();
}

// A key file of `text`, readable by its owner only.
std::string keyFile(const test::TestDir& dir, const std::string& name, const std::string& text) {
  const std::string path = (dir.path / name).string();
  {
    std::ofstream out(path);
    out << text;
  }
  std::filesystem::permissions(path, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write,
                               std::filesystem::perm_options::replace);
  return path;
}

TEST(ClientLink, WithASharedSecretATileJoinsOnlyOnceBothSidesHaveProvedIt) {
  test::TestDir dir("client_link");
  auth::SharedSecret ours, theirs;
  std::string error;
  ASSERT_TRUE(ours.load(keyFile(dir, "wall.key", "0123456789abcdef0123456789abcdef"), error)) << error;
  ASSERT_TRUE(theirs.load(keyFile(dir, "other.key", "another wall's key, 32 bytes lng"), error)) << error;
  constexpr std::uint64_t kSession = 7001;
  auto hub = std::make_unique<TileHub>(client::test::wall2x1(), kSession);
  hub->requireSecret(&ours);
  ASSERT_TRUE(hub->start("127.0.0.1", 0, error)) << error;

  // A tile with another key never joins, and is never welcomed.
  ClientLink stranger("127.0.0.1", hub->port(), hello(1), &theirs);
  stranger.start();
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(hub->tileStatus(1).connections, 0) << "the stranger never joins";
  EXPECT_EQ(stranger.state().session, 0u);

  // The wall's tile proves the key; its bounds, cameras and statistics follow.
  Box3 box;
  box.extend({-1.0, -2.0, -3.0});
  box.extend({1.0, 2.0, 3.0});
  ClientLink link("127.0.0.1", hub->port(), hello(0), &ours);
  link.announceSceneBounds(proto::sceneBoundsMessage(box, 12));
  link.start();
  // The bounds follow the proof (waiting for the connection first could pass
  // over them: a wait takes the events before the one it waits for).
  const HubEvent bounds = waitFor(*hub, HubEvent::Kind::kSceneBounds);
  ASSERT_EQ(bounds.tile, 0);
  EXPECT_EQ(bounds.bounds.triangles, 12u);
  EXPECT_TRUE(hub->tileStatus(0).connected);
  ASSERT_TRUE(welcomed(link, kSession));
  hub->sendCamera(camera(1));
  ASSERT_TRUE(eventually([&] { return link.state().latest_seq == 1; }));
  link.sendStats(stats(0, 1), kSession);
  EXPECT_EQ(waitFor(*hub, HubEvent::Kind::kFrameStats).stats.seq, 1u);
  EXPECT_EQ(stranger.state().latest_seq, 0u) << "the stranger got no camera";
  stranger.stop();
  link.stop();
}

TEST(ClientLink, ATileWithASecretRefusesAClientWithout) {
  test::TestDir dir("client_link");
  auth::SharedSecret secret;
  std::string error;
  ASSERT_TRUE(secret.load(keyFile(dir, "wall.key", "0123456789abcdef0123456789abcdef"), error)) << error;
  auto hub = startHub(8001);  // no secret: it welcomes the tile at once
  ClientLink link("127.0.0.1", hub->port(), hello(0), &secret);
  link.start();
  std::this_thread::sleep_for(500ms);
  hub->sendCamera(camera(1));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(link.state().session, 0u) << "a client that did not prove the secret is never taken";
  EXPECT_EQ(link.state().latest_seq, 0u);
  link.stop();
}

}  // namespace
}  // namespace tessera
