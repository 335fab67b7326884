// The tile hub over real loopback sockets. A fake tile server written with
// POSIX sockets connects, says hello, gets its welcome and cameras, and sends
// stats; bad connections (wrong magic, wrong tile count, messages of the wrong
// direction) are closed while the good ones keep working; a reconnecting tile
// replaces its old connection and gets the latest camera again.
#include "client/tile_hub.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include <gtest/gtest.h>

#include "common/protocol.h"
#include "common/wall.h"
#include "tests/client/hub_test_util.h"
#include "tests/client/test_walls.h"

namespace tessera::client {
namespace {

using namespace std::chrono_literals;

constexpr int kTimeoutMs = 5000;

// A tile server's end of one connection.
class FakeTile {
 public:
  // `receive_buffer_bytes` > 0 shrinks the socket's receive buffer (a slow
  // reader fills up sooner).
  explicit FakeTile(std::uint16_t port, int receive_buffer_bytes = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer_bytes > 0) {
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
    }
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
  }
  ~FakeTile() {
    if (fd_ >= 0) ::close(fd_);
  }
  FakeTile(const FakeTile&) = delete;
  FakeTile& operator=(const FakeTile&) = delete;

  bool connected() const { return connected_; }

  void sendBytes(const std::vector<std::uint8_t>& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return;  // the hub closed us; the test's expectations say so
      sent += static_cast<std::size_t>(n);
    }
  }
  void send(const proto::Message& message) { sendBytes(proto::encode(message)); }

  // The next message, or false on timeout, close or a protocol error.
  bool receive(proto::Message& out, int timeout_ms = kTimeoutMs) {
    for (;;) {
      const auto result = decoder_.next(out);
      if (result == proto::FrameDecoder::Result::kMessage) return true;
      if (result == proto::FrameDecoder::Result::kError) return false;
      if (!readSome(timeout_ms)) return false;
    }
  }

  template <typename T>
  T expect() {
    proto::Message message;
    EXPECT_TRUE(receive(message)) << "no message";
    EXPECT_TRUE(std::holds_alternative<T>(message)) << "message index " << message.index();
    return std::holds_alternative<T>(message) ? std::get<T>(message) : T{};
  }

  // True when the peer closes the connection (EOF or reset) within the
  // timeout, discarding whatever arrives before.
  bool closedByPeer(int timeout_ms = kTimeoutMs) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      std::uint8_t buffer[4096];
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) return true;
    }
    return false;
  }

  void closeNow() {
    ::close(fd_);
    fd_ = -1;
  }

 private:
  bool readSome(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    std::uint8_t buffer[4096];
    const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
    if (n <= 0) return false;
    decoder_.feed(buffer, static_cast<std::size_t>(n));
    return true;
  }

  int fd_ = -1;
  bool connected_ = false;
  proto::FrameDecoder decoder_;
};

proto::Hello hello(std::uint32_t tile, std::uint32_t tile_count = 2) {
  proto::Hello h;
  h.tile = tile;
  h.tile_count = tile_count;
  h.tile_width_px = 64;
  h.tile_height_px = 32;
  h.thumb_width_px = 16;
  h.thumb_height_px = 8;
  return h;
}

proto::CameraMsg camera(std::uint64_t seq) {
  proto::CameraMsg c;
  c.seq = seq;
  c.camera = lookAt({1.0, 2.0, 3.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.9);
  return c;
}

proto::FrameStats stats(std::uint32_t tile, std::uint64_t frame, std::uint64_t seq) {
  proto::FrameStats s;
  s.tile = tile;
  s.frame = frame;
  s.seq = seq;
  s.frame_ms = 12.5f;
  s.barrier_ms = 0.25f;
  return s;
}

// The next event of `kind` for `tile`, or an event with tile -1 after the
// timeout.
HubEvent waitFor(TileHub& hub, HubEvent::Kind kind, int tile) {
  return test::waitForEvent(hub, kind, tile, std::chrono::milliseconds(kTimeoutMs));
}

class TileHubTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_TRUE(hub_.start("127.0.0.1", 0, error)) << error;
    ASSERT_NE(hub_.port(), 0);
  }

  std::unique_ptr<FakeTile> connectTile(std::uint32_t tile, int receive_buffer_bytes = 0) {
    auto fake = std::make_unique<FakeTile>(hub_.port(), receive_buffer_bytes);
    EXPECT_TRUE(fake->connected());
    fake->send(hello(tile));
    const proto::Welcome welcome = fake->expect<proto::Welcome>();
    EXPECT_EQ(welcome.session, kSession);
    EXPECT_EQ(welcome.tile_count, 2u);
    return fake;
  }

  static constexpr std::uint64_t kSession = 1234567;
  WallConfig wall_ = test::wall2x1();
  TileHub hub_{wall_, kSession};
};

TEST_F(TileHubTest, HelloWelcomeCameraStats) {
  EXPECT_EQ(hub_.missingTiles(), (std::vector<int>{0, 1}));
  auto tile0 = connectTile(0);
  EXPECT_EQ(waitFor(hub_, HubEvent::Kind::kTileConnected, 0).hello.thumb_width_px, 16u);
  EXPECT_TRUE(hub_.tileStatus(0).connected);
  EXPECT_EQ(hub_.missingTiles(), (std::vector<int>{1}));

  hub_.sendCamera(camera(1));
  const proto::CameraMsg received = tile0->expect<proto::CameraMsg>();
  EXPECT_EQ(received.seq, 1u);
  EXPECT_EQ(received.camera.position, camera(1).camera.position);

  tile0->send(stats(0, 0, 1));
  const HubEvent event = waitFor(hub_, HubEvent::Kind::kFrameStats, 0);
  ASSERT_EQ(event.tile, 0);
  EXPECT_EQ(event.stats.seq, 1u);
  EXPECT_FLOAT_EQ(event.stats.frame_ms, 12.5f);

  proto::Thumbnail thumbnail;
  thumbnail.tile = 0;
  thumbnail.frame = 0;
  thumbnail.seq = 1;
  thumbnail.width = 16;
  thumbnail.height = 8;
  thumbnail.rgb.assign(16 * 8 * 3, 77);
  tile0->send(thumbnail);
  const HubEvent thumb_event = waitFor(hub_, HubEvent::Kind::kThumbnail, 0);
  ASSERT_EQ(thumb_event.tile, 0);
  EXPECT_EQ(thumb_event.thumbnail.rgb.size(), 16u * 8u * 3u);
  EXPECT_EQ(hub_.thumbnailsReceived(), 1u);

  auto tile1 = connectTile(1);
  // The latest camera follows the welcome of a tile that connects later.
  EXPECT_EQ(tile1->expect<proto::CameraMsg>().seq, 1u);
  EXPECT_TRUE(hub_.waitAllConnected(std::chrono::milliseconds(kTimeoutMs)));
}

TEST_F(TileHubTest, BadMagicClosesOnlyThatConnection) {
  auto tile0 = connectTile(0);
  FakeTile bad(hub_.port());
  ASSERT_TRUE(bad.connected());
  std::vector<std::uint8_t> garbage = proto::encode(hello(1));
  garbage[0] ^= 0xFF;
  bad.sendBytes(garbage);
  EXPECT_TRUE(bad.closedByPeer());

  hub_.sendCamera(camera(7));
  EXPECT_EQ(tile0->expect<proto::CameraMsg>().seq, 7u);
  tile0->send(stats(0, 3, 7));
  EXPECT_EQ(waitFor(hub_, HubEvent::Kind::kFrameStats, 0).stats.frame, 3u);
}

TEST_F(TileHubTest, WrongTileCountIsRefused) {
  auto tile0 = connectTile(0);
  FakeTile wrong(hub_.port());
  ASSERT_TRUE(wrong.connected());
  wrong.send(hello(1, 3));
  proto::Message message;
  EXPECT_FALSE(wrong.receive(message, 2000)) << "no welcome for a 3-tile server";
  EXPECT_TRUE(wrong.closedByPeer());
  EXPECT_FALSE(hub_.tileStatus(1).connected);

  hub_.sendCamera(camera(2));
  EXPECT_EQ(tile0->expect<proto::CameraMsg>().seq, 2u);
}

TEST_F(TileHubTest, OutOfRangeTileAndWrongSizeAreRefused) {
  FakeTile out_of_range(hub_.port());
  out_of_range.send(hello(2));
  EXPECT_TRUE(out_of_range.closedByPeer());

  FakeTile wrong_size(hub_.port());
  proto::Hello h = hello(0);
  h.tile_width_px = 128;
  wrong_size.send(h);
  EXPECT_TRUE(wrong_size.closedByPeer());
  EXPECT_EQ(hub_.missingTiles(), (std::vector<int>{0, 1}));
}

TEST_F(TileHubTest, UnexpectedMessagesCloseTheConnection) {
  auto tile0 = connectTile(0);
  tile0->send(camera(5));  // a client->server message from a server
  EXPECT_TRUE(tile0->closedByPeer());
  EXPECT_EQ(waitFor(hub_, HubEvent::Kind::kTileDisconnected, 0).tile, 0);

  FakeTile early(hub_.port());
  early.send(stats(0, 0, 0));  // stats before hello
  EXPECT_TRUE(early.closedByPeer());

  auto tile1 = connectTile(1);
  tile1->send(stats(0, 0, 0));  // names another tile
  EXPECT_TRUE(tile1->closedByPeer());
}

TEST_F(TileHubTest, ReconnectReplacesTheOldConnectionAndResendsTheCamera) {
  auto first = connectTile(0);
  hub_.sendCamera(camera(3));
  EXPECT_EQ(first->expect<proto::CameraMsg>().seq, 3u);

  auto second = connectTile(0);
  EXPECT_EQ(second->expect<proto::CameraMsg>().seq, 3u);
  EXPECT_TRUE(first->closedByPeer());
  EXPECT_TRUE(hub_.tileStatus(0).connected);
  EXPECT_EQ(hub_.tileStatus(0).connections, 2);

  hub_.sendCamera(camera(4));
  EXPECT_EQ(second->expect<proto::CameraMsg>().seq, 4u);
}

TEST_F(TileHubTest, DisconnectIsReportedAndTheTileIsMissingAgain) {
  auto tile0 = connectTile(0);
  tile0->closeNow();
  const HubEvent event = waitFor(hub_, HubEvent::Kind::kTileDisconnected, 0);
  EXPECT_EQ(event.tile, 0);
  EXPECT_FALSE(event.reason.empty());
  EXPECT_EQ(hub_.missingTiles(), (std::vector<int>{0, 1}));
}

TEST_F(TileHubTest, QuitIsFlushedAndTheLinksCloseGracefully) {
  auto tile0 = connectTile(0);
  auto tile1 = connectTile(1);
  proto::Control quit;
  quit.command = proto::ControlCommand::kQuit;
  hub_.sendControl(quit);
  EXPECT_TRUE(hub_.flush(std::chrono::milliseconds(kTimeoutMs)));
  EXPECT_EQ(tile0->expect<proto::Control>().command, proto::ControlCommand::kQuit);
  EXPECT_EQ(tile1->expect<proto::Control>().command, proto::ControlCommand::kQuit);
  // The servers' last stats still arrive after the quit; then they close.
  tile0->send(stats(0, 9, 0));
  EXPECT_EQ(waitFor(hub_, HubEvent::Kind::kFrameStats, 0).stats.frame, 9u);
  tile0->closeNow();
  tile1->closeNow();
  EXPECT_TRUE(hub_.closeGracefully(std::chrono::milliseconds(kTimeoutMs)));
}

TEST_F(TileHubTest, GracefulCloseHalfClosesTheLink) {
  auto tile0 = connectTile(0);
  hub_.sendCamera(camera(1));
  // The hub's FIN follows the camera; the tile sees the camera, then EOF.
  EXPECT_FALSE(hub_.closeGracefully(300ms));  // tile 0 has not closed its end
  EXPECT_EQ(tile0->expect<proto::CameraMsg>().seq, 1u);
  EXPECT_TRUE(tile0->closedByPeer());
}

// A server that stops reading: the hub's queue for it stays bounded, each
// camera replacing the one still waiting (far more than the kernel buffers
// hold are sent), yet what it then reads is in order, ends with the newest camera and
// still carries the kQuit sent after them.
TEST_F(TileHubTest, AServerThatStopsReadingGetsTheNewestCameraAndTheQuit) {
  auto tile0 = connectTile(0, 4096);
  constexpr std::uint64_t kCameras = 100000;  // ~12.8 MB of kCamera frames
  for (std::uint64_t seq = 1; seq <= kCameras; ++seq) hub_.sendCamera(camera(seq));
  proto::Control quit;
  quit.command = proto::ControlCommand::kQuit;
  hub_.sendControl(quit);

  std::uint64_t cameras = 0, last_seq = 0;
  bool in_order = true, quit_seen = false;
  proto::Message message;
  while (!quit_seen && tile0->receive(message)) {
    if (const auto* received = std::get_if<proto::CameraMsg>(&message)) {
      in_order = in_order && received->seq > last_seq;
      last_seq = received->seq;
      ++cameras;
    } else {
      const auto* control = std::get_if<proto::Control>(&message);
      ASSERT_NE(control, nullptr) << "message index " << message.index();
      EXPECT_EQ(control->command, proto::ControlCommand::kQuit);
      quit_seen = true;
    }
  }
  EXPECT_TRUE(quit_seen);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(last_seq, kCameras);
  EXPECT_LT(cameras, kCameras) << "no camera was dropped";
  EXPECT_TRUE(hub_.flush(std::chrono::milliseconds(kTimeoutMs)));
}

TEST_F(TileHubTest, SceneBoundsComeFromTileZeroOnly) {
  auto tile0 = connectTile(0);
  proto::SceneBounds bounds;
  bounds.tile = 0;
  bounds.triangles = 12;
  bounds.min = {-1.0, -2.0, -3.0};
  bounds.max = {1.0, 2.0, 3.0};
  tile0->send(bounds);
  const HubEvent event = waitFor(hub_, HubEvent::Kind::kSceneBounds, 0);
  ASSERT_EQ(event.tile, 0);
  EXPECT_EQ(event.bounds.triangles, 12u);
  EXPECT_EQ(event.bounds.max, bounds.max);

  auto tile1 = connectTile(1);
  bounds.tile = 1;
  tile1->send(bounds);  // only tile 0 reports the scene
  EXPECT_TRUE(tile1->closedByPeer());
  EXPECT_EQ(waitFor(hub_, HubEvent::Kind::kTileDisconnected, 1).tile, 1);
  EXPECT_TRUE(hub_.tileStatus(0).connected);
}

TEST(TileHubStart, RefusesAnAddressInUse) {
  const WallConfig wall = test::wall2x1();
  TileHub first(wall, 1);
  std::string error;
  ASSERT_TRUE(first.start("127.0.0.1", 0, error)) << error;
  TileHub second(wall, 2);
  EXPECT_FALSE(second.start("127.0.0.1", first.port(), error));
  EXPECT_NE(error.find("cannot listen on 127.0.0.1:"), std::string::npos) << error;
  EXPECT_FALSE(second.start("not-an-address", 0, error));
}

TEST(DescribeTiles, NamesIndexColumnAndRow) {
  const WallConfig wall = test::wall2x2Small();
  const int a = wall.tileAt(1, 0), b = wall.tileAt(1, 1);
  EXPECT_EQ(describeTiles(wall, {a, b}),
            std::to_string(a) + " (column 1, row 0), " + std::to_string(b) + " (column 1, row 1)");
}

}  // namespace
}  // namespace tessera::client
