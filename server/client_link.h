// A tile server's TCP link to tessera-client: connects (and reconnects, for
// as long as the server runs), announces the tile (and, on tile 0, the
// scene's bounds), receives the camera
// stream, and sends frame statistics and thumbnails back. With a shared
// secret (auth/shared_secret.h) the client and the tile prove it to each
// other first: nothing but the handshake crosses the link before, and a
// client that cannot prove it is dropped, its reason logged, and the link
// tries again.
//
// Threads: the link runs its own Asio thread. Every public method may be
// called from the render thread; none of them blocks on the network.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "auth/shared_secret.h"
#include "common/image.h"
#include "common/protocol.h"

namespace tessera {

struct LinkState {
  std::uint64_t session = 0;     // 0: never welcomed by a client
  std::uint64_t latest_seq = 0;  // newest camera of `session`, 0: none yet
  bool connected = false;
  bool quit = false;  // a client asked the servers to exit
};

class ClientLink {
 public:
  // `hello` is what the link announces on every (re)connection. `secret`
  // (may be null: none) must outlive the link.
  ClientLink(std::string host, std::uint16_t port, proto::Hello hello, const auth::SharedSecret* secret = nullptr);
  ~ClientLink();
  ClientLink(const ClientLink&) = delete;
  ClientLink& operator=(const ClientLink&) = delete;

  // Tile 0's link also tells every client it connects to the scene's box:
  // `bounds` goes right after the kHello on every (re)connection. Call
  // before start().
  void announceSceneBounds(const proto::SceneBounds& bounds);

  void start();
  // Sends what is queued (for at most `flush_ms`), then closes.
  void stop(int flush_ms = 1000);

  LinkState state() const;
  // The camera `seq` of `session`, if it is still among the most recent
  // kCameraHistory cameras received.
  bool camera(std::uint64_t session, std::uint64_t seq, proto::CameraMsg& out) const;
  // The smallest seq > after_seq of a camera of `session` that carries
  // kCameraCapture, or kNoCapture (server/no_capture.h) when none is held.
  std::uint64_t firstCaptureAfter(std::uint64_t session, std::uint64_t after_seq) const;

  // Queued in order; when more than kMaxQueuedStats wait (client slow), the
  // oldest are dropped. Statistics of a frame drawn for another session than
  // the one the current client welcomed are dropped: a restarted client only
  // hears of its own cameras.
  void sendStats(const proto::FrameStats& stats, std::uint64_t session);
  // True when no thumbnail is waiting to be sent: only then is it worth
  // reading pixels back for one. When one still waits, this frame's
  // thumbnail is counted as dropped.
  bool thumbnailWanted();
  // Takes a full-resolution tile drawn for `session`; the link thread
  // downsamples it by `factor`, encodes and sends it, unless the client of
  // that session is gone by then. Replaces a thumbnail that is still waiting
  // (dropped, never queued).
  void offerThumbnail(RgbImage tile, int factor, std::uint64_t frame, std::uint64_t seq, std::uint64_t session);

  std::uint64_t thumbnailsSent() const;
  std::uint64_t thumbnailsDropped() const;

  static constexpr std::size_t kCameraHistory = 1024;
  static constexpr std::size_t kMaxQueuedStats = 4096;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace tessera
