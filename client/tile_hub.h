// The client's side of the tile links: a TCP listener that every tile server
// connects to (common/protocol.h), one connection per tile. Validates each
// kHello against the wall, answers kWelcome, streams cameras and control to
// every tile and hands the servers' frame stats, thumbnails and tile 0's
// scene bounds to the main thread as events.
//
// Threads: start() runs one networking thread (the only code that touches
// sockets). Every public member may be called from any other thread (in
// practice the main thread); none may be called from inside the hub. Bad
// input on one connection (a protocol error, an unexpected message, a refused
// kHello) closes that connection only, with a logged reason naming the tile.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "auth/shared_secret.h"
#include "common/protocol.h"
#include "common/wall.h"

namespace tessera::client {

// Something the networking thread observed. `received` is taken when the
// bytes were decoded.
struct HubEvent {
  enum class Kind {
    kTileConnected,     // `hello` holds the accepted kHello of `tile`
    kTileDisconnected,  // `reason` says why (peer closed, protocol error, replaced)
    kFrameStats,        // `stats`
    kThumbnail,         // `thumbnail`
    kSceneBounds,       // `bounds`, from tile 0 (right after its kHello)
  };
  Kind kind = Kind::kFrameStats;
  int tile = -1;
  std::chrono::steady_clock::time_point received;
  proto::Hello hello;
  proto::FrameStats stats;
  proto::Thumbnail thumbnail;
  proto::SceneBounds bounds;
  std::string reason;
};

// What the hub knows about one tile, as seen by the caller.
struct TileLinkStatus {
  bool connected = false;  // a validated connection is registered for the tile
  proto::Hello hello;      // the last accepted kHello (valid once ever connected)
  int connections = 0;     // accepted kHellos for this tile so far (reconnects count)
};

class TileHub {
 public:
  // `wall` is copied. `session` goes into every kWelcome; it must grow from one
  // client run to the next (see sessionNow()).
  TileHub(const WallConfig& wall, std::uint64_t session);
  ~TileHub();  // stop()
  // With a shared secret (auth/shared_secret.h), every tile must prove it
  // before it joins the wall (its kHello is answered with a challenge, and
  // nothing else is taken from it until its proof matches); one that cannot
  // is refused, the reason logged, and the tile it claims to be is left as
  // it was. Call before start(); `secret` must outlive the hub.
  void requireSecret(const auth::SharedSecret* secret);
  TileHub(const TileHub&) = delete;
  TileHub& operator=(const TileHub&) = delete;

  // Binds `bind_address`:`port` (port 0 picks a free one), listens and starts
  // the networking thread. Returns false and sets `error` (naming the address
  // and the system's reason) when the address cannot be bound. Call once.
  bool start(const std::string& bind_address, std::uint16_t port, std::string& error);
  // The bound port (useful after start() with port 0); 0 before start().
  std::uint16_t port() const;
  // Closes every connection and joins the networking thread. Queued writes
  // that have not reached the kernel are lost; use flush()/closeGracefully().
  void stop();

  std::uint64_t session() const { return session_; }

  // Waits until every tile of the wall has a validated connection. Returns
  // true when they all have; false after `timeout`.
  bool waitAllConnected(std::chrono::milliseconds timeout);
  // Tiles (indices into wall.tiles) without a validated connection, ascending.
  std::vector<int> missingTiles() const;
  TileLinkStatus tileStatus(int tile) const;

  // Queues `camera` to every connected tile and remembers it as the latest:
  // a tile that connects (or reconnects) later receives it right after its
  // kWelcome. The frame is encoded once; each connection writes in order.
  // A camera still waiting on a connection when a newer one is queued is
  // dropped there (a server that reads slowly or not at all, or a busy
  // client, gets the newest camera next); kWelcome, control frames and
  // cameras marked for capture never are. Ranks that miss a dropped camera
  // get it from another rank (server/frame_sync.h).
  void sendCamera(const proto::CameraMsg& camera);
  // Queues `control` to every connected tile (not remembered).
  void sendControl(const proto::Control& control);
  // Waits until every queued write has been handed to the kernel (or its
  // connection has closed). Returns false after `timeout`.
  bool flush(std::chrono::milliseconds timeout);
  // Half-closes every connection once its queue is written (FIN after the
  // last byte), keeps reading until each peer closes, and returns true when
  // all have closed; false after `timeout` (the rest stay open until stop()).
  bool closeGracefully(std::chrono::milliseconds timeout);

  // Moves the pending events into `out` (appending), waiting up to `timeout`
  // for at least one. Returns true when any were moved. Undrained thumbnails
  // of one tile are coalesced: only the newest waits in the queue.
  bool waitEvents(std::vector<HubEvent>& out, std::chrono::milliseconds timeout);
  // Thumbnails decoded so far, coalesced ones included.
  std::uint64_t thumbnailsReceived() const;

 private:
  struct Impl;
  std::uint64_t session_;
  std::unique_ptr<Impl> impl_;
};

// Microseconds since the Unix epoch, now: the session of a client run.
std::uint64_t sessionNow();

// "1 (column 1, row 0), 3 (column 1, row 1)" for the given tiles.
std::string describeTiles(const WallConfig& wall, const std::vector<int>& tiles);

}  // namespace tessera::client
