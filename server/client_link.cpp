// The tile server's side of the camera link (Boost.Asio, one thread): a
// reconnect loop, a validating frame decoder per connection, a ring of recent
// cameras, and a send path that never blocks the render loop: statistics in a
// bounded queue, thumbnails in a one-slot mailbox that newer ones overwrite.
#include "server/client_link.h"

#include "server/no_capture.h"

#include <cassert>
#include <chrono>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange unincluded

#include <boost/asio.hpp>

namespace tessera {

namespace asio = boost::asio;
using asio::ip::tcp;

struct ClientLink::Impl : std::enable_shared_from_this<ClientLink::Impl> {
  Impl(std::string h, std::uint16_t p, proto::Hello hi, const auth::SharedSecret* s)
      : host(std::move(h)), port(p), hello(hi), secret(s), socket(io), retry(io) {}

  // ---- configuration
  std::string host;
  std::uint16_t port;
  proto::Hello hello;
  const auth::SharedSecret* secret;        // null: no handshake
  std::vector<std::uint8_t> bounds_frame;  // empty: not announced (tiles other than 0)

  // ---- Asio objects, touched only on the link thread
  asio::io_context io;
  tcp::socket socket;
  asio::steady_timer retry;
  std::vector<tcp::resolver::results_type::value_type> endpoints;
  std::thread thread;
  proto::FrameDecoder decoder;
  std::array<std::uint8_t, 64 * 1024> read_buf{};
  bool writing = false;
  bool announced_waiting = false;
  // The shared secret's handshake on this connection (link thread only).
  bool challenged = false;  // kTileProof sent for the client's challenge
  bool proven = false;      // the client proved the secret: it may drive the tile
  auth::Nonce client_nonce{}, tile_nonce{};
  // The hello, tile 0's bounds and the handshake, ahead of everything else.
  std::deque<std::vector<std::uint8_t>> handshake_queue;
  std::vector<std::uint8_t> write_buf;

  // ---- shared with the render thread, under `mutex`
  mutable std::mutex mutex;
  LinkState st;
  bool welcomed = false;
  std::map<std::uint64_t, proto::CameraMsg> cameras;  // seq -> camera, current session
  std::deque<std::vector<std::uint8_t>> stats_queue;
  // The last frame's statistics, sent again after a reconnection to the same
  // client session: the report of a frame drawn while the link was down (or
  // lost with the dying socket's buffers) would otherwise never arrive, and
  // a lockstep client would wait for it forever. The client drops the copy
  // when it had the original.
  std::vector<std::uint8_t> last_stats;
  std::uint64_t last_stats_session = 0;
  bool thumb_pending = false;
  RgbImage thumb_tile;
  int thumb_factor = 8;
  std::uint64_t thumb_frame = 0, thumb_seq = 0, thumb_session = 0;
  std::uint64_t thumbs_sent = 0, thumbs_dropped = 0;
  bool stopping = false;

  void log(const std::string& what) { std::fprintf(stderr, "[tile %u] %s\n", hello.tile, what.c_str()); }

  void connect() {
    tcp::resolver resolver(io);
    boost::system::error_code ec;
    auto results = resolver.resolve(host, std::to_string(port), ec);
    if (ec) {
      log("cannot resolve " + host + ": " + ec.message() + "; retrying");
      scheduleReconnect(1000);
      return;
    }
    endpoints.assign(results.begin(), results.end());
    connectTo(0, boost::system::error_code());
  }

  // Tries endpoints[index..] in turn. The receive buffer is left to the
  // kernel's autotuning: a backlog there costs no freshness, since every read
  // takes all that has arrived and the render loop draws the newest camera,
  // while a small fixed buffer closes the TCP window whenever the link thread
  // waits for a CPU, and the client's cameras wait for it to reopen.
  void connectTo(std::size_t index, boost::system::error_code last_error) {
    if (index >= endpoints.size()) {
      if (!announced_waiting) {
        log("waiting for tessera-client at " + host + ":" + std::to_string(port) + " (" + last_error.message() + ")");
        announced_waiting = true;
      }
      scheduleReconnect(200);
      return;
    }
    boost::system::error_code ec;
    socket.close(ec);
    socket.open(endpoints[index].endpoint().protocol(), ec);
    if (ec) {
      connectTo(index + 1, ec);
      return;
    }
    auto self = shared_from_this();
    socket.async_connect(endpoints[index].endpoint(), [this, self, index](boost::system::error_code e) {
      if (e) {
        socket.close();
        if (e != asio::error::operation_aborted && !stopping) connectTo(index + 1, e);
        return;
      }
      announced_waiting = false;
      socket.set_option(tcp::no_delay(true));
      decoder = proto::FrameDecoder();
      {
        std::lock_guard<std::mutex> lock(mutex);
        st.connected = true;
        welcomed = false;
        challenged = proven = false;
        // The hello goes first, ahead of anything queued, then tile 0's
        // scene bounds (with a secret, once the client has proved it).
        handshake_queue.clear();
        handshake_queue.push_back(proto::encode(hello));
        if (!bounds_frame.empty() && !secret) handshake_queue.push_back(bounds_frame);
      }
      log("connected to tessera-client at " + host + ":" + std::to_string(port));
      readMore();
      pump();
    });
  }

  void scheduleReconnect(int delay_ms) {
    if (stopping) return;
    auto self = shared_from_this();
    retry.expires_after(std::chrono::milliseconds(delay_ms));
    retry.async_wait([this, self](boost::system::error_code e) {
      if (!e && !stopping) connect();
    });
  }

  void drop(const std::string& why) {
    if (!socket.is_open()) return;
    bool quitting;
    {
      std::lock_guard<std::mutex> lock(mutex);
      quitting = st.quit;
    }
    // After a quit the client closing its end is the expected goodbye.
    if (!quitting) log("closing client connection: " + why);
    boost::system::error_code ignored;
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
    {
      std::lock_guard<std::mutex> lock(mutex);
      st.connected = false;
      welcomed = false;
      // Statistics and pictures for a client that is gone are of no use to
      // the next one.
      stats_queue.clear();
      thumb_pending = false;
      thumb_tile = RgbImage();
    }
    writing = false;
    scheduleReconnect(200);
  }

  void readMore() {
    auto self = shared_from_this();
    socket.async_read_some(asio::buffer(read_buf), [this, self](boost::system::error_code e, std::size_t n) {
      if (e) {
        if (e != asio::error::operation_aborted) drop(e == asio::error::eof ? "client closed the link" : e.message());
        return;
      }
      decoder.feed(read_buf.data(), n);
      proto::Message m;
      for (;;) {
        const auto r = decoder.next(m);
        if (r == proto::FrameDecoder::Result::kNeedMore) break;
        if (r == proto::FrameDecoder::Result::kError) {
          drop("protocol error: " + decoder.error());
          return;
        }
        if (!handle(m)) return;
      }
      readMore();
    });
  }

  // The shared secret's handshake: true when `m` was part of it (handled),
  // false otherwise; `dropped` when the connection was dropped.
  bool handshake(const proto::Message& m, bool& dropped) {
    dropped = false;
    const auto refuse = [&](const std::string& why) {
      drop(why);
      dropped = true;
      return true;
    };
    if (auto* c = std::get_if<proto::Challenge>(&m)) {
      if (!secret) return refuse("the client asks for a shared secret (--secret FILE); this server has none");
      if (challenged) return refuse("a second challenge on one connection");
      client_nonce = c->client_nonce;
      tile_nonce = auth::freshNonce();
      proto::TileProof proof;
      proof.tile = hello.tile;
      proof.tile_nonce = tile_nonce;
      proof.proof = secret->tileProof(hello.tile, client_nonce, tile_nonce);
      challenged = true;
      handshake_queue.push_back(proto::encode(proof));
      asio::post(io, [self = shared_from_this()] { self->pump(); });
      return true;
    }
    if (auto* p = std::get_if<proto::ClientProof>(&m)) {
      if (!secret) return refuse("the client sent a proof; this server has no shared secret");
      if (!challenged || proven) return refuse("a client proof out of turn");
      if (!auth::sameProof(p->proof, secret->clientProof(hello.tile, client_nonce, tile_nonce))) {
        return refuse("the client's proof does not match this server's secret: not the wall's client");
      }
      proven = true;
      log("the client proved the shared secret");
      if (!bounds_frame.empty()) handshake_queue.push_back(bounds_frame);
      asio::post(io, [self = shared_from_this()] { self->pump(); });
      return true;
    }
    if (secret && !proven) {
      return refuse(std::string("the client sent a ") + proto::messageTypeName(typeOfMessage(m)) +
                    " message before proving the shared secret (does it have --secret?)");
    }
    return false;
  }

  // Returns false when the connection was dropped.
  bool handle(const proto::Message& m) {
    bool dropped = false;
    if (handshake(m, dropped)) return !dropped;
    if (auto* w = std::get_if<proto::Welcome>(&m)) {
      if (w->tile_count != hello.tile_count) {
        drop("client drives a wall of " + std::to_string(w->tile_count) + " tiles, this one has " +
             std::to_string(hello.tile_count));
        return false;
      }
      bool repeat = false;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (w->session != st.session) {
          st.session = w->session;
          st.latest_seq = 0;
          cameras.clear();
        }
        welcomed = true;
        repeat = !last_stats.empty() && last_stats_session == st.session;
        if (repeat) stats_queue.push_back(last_stats);
      }
      if (repeat) asio::post(io, [self = shared_from_this()] { self->pump(); });
      return true;
    }
    if (auto* c = std::get_if<proto::CameraMsg>(&m)) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!welcomed) {
        lockedDropLater("camera before welcome");
        return false;
      }
      if (c->seq == 0 || c->seq < st.latest_seq) {
        lockedDropLater("camera sequence went backwards: " + std::to_string(c->seq) + " after " +
                        std::to_string(st.latest_seq));
        return false;
      }
      cameras[c->seq] = *c;
      while (cameras.size() > kCameraHistory) cameras.erase(cameras.begin());
      st.latest_seq = c->seq;
      return true;
    }
    if (auto* k = std::get_if<proto::Control>(&m)) {
      if (k->command == proto::ControlCommand::kQuit) {
        std::lock_guard<std::mutex> lock(mutex);
        st.quit = true;
      }
      return true;
    }
    drop(std::string("unexpected ") + proto::messageTypeName(typeOfMessage(m)) + " message from the client");
    return false;
  }

  // drop() takes the mutex itself; called with it held, defer the drop.
  void lockedDropLater(std::string why) {
    auto self = shared_from_this();
    asio::post(io, [this, self, why = std::move(why)] { drop(why); });
  }

  // Starts the next write if none is in flight: the hello and the handshake
  // first, then statistics, then the thumbnail.
  void pump() {
    if (writing || !socket.is_open()) return;
    RgbImage tile;
    proto::Thumbnail t;
    int factor = 1;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!st.connected) return;
      if (!handshake_queue.empty()) {
        write_buf = std::move(handshake_queue.front());
        handshake_queue.pop_front();
      } else if (secret && !proven) {
        return;  // nothing but the handshake before the client has proved the secret
      } else if (!stats_queue.empty()) {
        write_buf = std::move(stats_queue.front());
        stats_queue.pop_front();
      } else if (thumb_pending && welcomed && thumb_session == st.session) {
        tile = std::move(thumb_tile);
        factor = thumb_factor;
        t.frame = thumb_frame;
        t.seq = thumb_seq;
        thumb_pending = false;
        ++thumbs_sent;
      } else {
        return;
      }
    }
    if (tile.width > 0) {
      // Downsampled here, outside the lock and off the render thread.
      RgbImage small = downsample(tile, factor);
      t.tile = hello.tile;
      t.width = static_cast<std::uint16_t>(small.width);
      t.height = static_cast<std::uint16_t>(small.height);
      t.rgb = std::move(small.pixels);
      write_buf = proto::encode(t);
    }
    writing = true;
    auto self = shared_from_this();
    asio::async_write(socket, asio::buffer(write_buf), [this, self](boost::system::error_code e, std::size_t) {
      writing = false;
      if (e) {
        if (e != asio::error::operation_aborted) drop("send failed: " + e.message());
        return;
      }
      pump();
    });
  }
};

ClientLink::ClientLink(std::string host, std::uint16_t port, proto::Hello hello, const auth::SharedSecret* secret)
    : impl_(std::make_shared<Impl>(std::move(host), port, hello, secret)) {}

ClientLink::~ClientLink() { stop(0); }

void ClientLink::announceSceneBounds(const proto::SceneBounds& bounds) {
  assert(!impl_->thread.joinable() && "announce before start()");
  impl_->bounds_frame = proto::encode(bounds);
}

void ClientLink::start() {
  auto impl = impl_;
  asio::post(impl->io, [impl] { impl->connect(); });
  impl->thread = std::thread([impl] {
    auto guard = asio::make_work_guard(impl->io);
    impl->io.run();
  });
}

void ClientLink::stop(int flush_ms) {
  auto impl = impl_;
  if (!impl->thread.joinable()) return;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(flush_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(impl->mutex);
      if (!impl->st.connected || impl->stats_queue.empty()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  asio::post(impl->io, [impl] {
    impl->stopping = true;
    boost::system::error_code ignored;
    impl->retry.cancel();
    impl->socket.close(ignored);
    impl->io.stop();
  });
  impl->thread.join();
  // The stopped context still holds the aborted handlers of the closed socket
  // and timer, each keeping a reference to impl: run them (they see
  // `stopping` or operation_aborted and return) so that impl is freed.
  impl->io.restart();
  impl->io.poll();
}

LinkState ClientLink::state() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->st;
}

bool ClientLink::camera(std::uint64_t session, std::uint64_t seq, proto::CameraMsg& out) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (session != impl_->st.session) return false;
  auto it = impl_->cameras.find(seq);
  if (it == impl_->cameras.end()) return false;
  out = it->second;
  return true;
}

std::uint64_t ClientLink::firstCaptureAfter(std::uint64_t session, std::uint64_t after_seq) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (session != impl_->st.session) return kNoCapture;
  for (auto it = impl_->cameras.upper_bound(after_seq); it != impl_->cameras.end(); ++it) {
    if (it->second.flags & proto::kCameraCapture) return it->first;
  }
  return kNoCapture;
}

void ClientLink::sendStats(const proto::FrameStats& stats, std::uint64_t session) {
  auto impl = impl_;
  {
    std::lock_guard<std::mutex> lock(impl->mutex);
    impl->last_stats = proto::encode(stats);
    impl->last_stats_session = session;
    if (!impl->st.connected || !impl->welcomed || session != impl->st.session) return;
    impl->stats_queue.push_back(impl->last_stats);
    while (impl->stats_queue.size() > kMaxQueuedStats) impl->stats_queue.pop_front();
  }
  asio::post(impl->io, [impl] { impl->pump(); });
}

bool ClientLink::thumbnailWanted() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->st.connected || !impl_->welcomed) return false;
  if (impl_->thumb_pending) {
    ++impl_->thumbs_dropped;
    return false;
  }
  return true;
}

void ClientLink::offerThumbnail(RgbImage tile, int factor, std::uint64_t frame, std::uint64_t seq,
                                std::uint64_t session) {
  auto impl = impl_;
  {
    std::lock_guard<std::mutex> lock(impl->mutex);
    if (impl->thumb_pending) ++impl->thumbs_dropped;  // not after thumbnailWanted(); kept as a guard
    impl->thumb_tile = std::move(tile);
    impl->thumb_factor = factor;
    impl->thumb_frame = frame;
    impl->thumb_seq = seq;
    impl->thumb_session = session;
    impl->thumb_pending = true;
  }
  asio::post(impl->io, [impl] { impl->pump(); });
}

std::uint64_t ClientLink::thumbnailsSent() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->thumbs_sent;
}

std::uint64_t ClientLink::thumbnailsDropped() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->thumbs_dropped;
}

}  // namespace tessera
