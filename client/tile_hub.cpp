// The tile links over Boost.Asio: one acceptor, one connection object per tile
// server (async read -> proto::FrameDecoder -> events; an in-order write queue
// of shared, once-encoded frames, bounded by dropping superseded cameras), all
// on one networking thread. State the main thread reads (tile status, events,
// pending writes) sits behind a mutex.
#include "client/tile_hub.h"

#include <array>
#include <cassert>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <utility>

#include <boost/asio.hpp>

#include "client/client_log.h"
#include "client/write_queue.h"

namespace tessera::client {

namespace asio = boost::asio;
using asio::ip::tcp;
using Frame = EncodedFrame;

namespace {

constexpr std::chrono::seconds kHelloTimeout{10};
constexpr std::size_t kReadChunkBytes = 64 * 1024;

Frame encodeShared(const proto::Message& message) {
  return std::make_shared<const std::vector<std::uint8_t>>(proto::encode(message));
}

std::string endpointText(const tcp::socket& socket) {
  boost::system::error_code ec;
  const tcp::endpoint peer = socket.remote_endpoint(ec);
  if (ec) return "an unknown peer";
  std::ostringstream text;
  text << peer.address().to_string() << ':' << peer.port();
  return text.str();
}

}  // namespace

struct TileHub::Impl {
  class Connection;

  Impl(const WallConfig& wall_config, std::uint64_t session_id)
      : wall_(wall_config),
        session_(session_id),
        by_tile_(static_cast<std::size_t>(wall_config.tileCount())),
        status_(static_cast<std::size_t>(wall_config.tileCount())),
        queued_thumbnail_(static_cast<std::size_t>(wall_config.tileCount()), -1) {}

  // Declared first so that it is destroyed last: sockets and timers below
  // must go before their io_context.
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_{io_.get_executor()};
  tcp::acceptor acceptor_{io_};
  std::thread thread_;
  bool running_ = false;  // main thread only
  std::uint16_t bound_port_ = 0;

  const WallConfig wall_;
  const std::uint64_t session_;
  const auth::SharedSecret* secret_ = nullptr;  // null: tiles join without a proof

  // Networking thread only.
  std::vector<std::shared_ptr<Connection>> by_tile_;
  std::set<std::shared_ptr<Connection>> all_;
  Frame latest_camera_;

  // Shared with the callers, under `mutex_`.
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<TileLinkStatus> status_;
  std::vector<HubEvent> events_;
  std::vector<int> queued_thumbnail_;  // index into `events_` per tile, or -1
  std::size_t pending_ops_ = 0;        // posted to the networking thread, not run yet
  std::size_t pending_writes_ = 0;     // frames queued on connections, not yet written
  std::uint64_t thumbnails_ = 0;

  void accept();
  void post(std::function<void()> op);
  void pushEvent(HubEvent event);
  void registerTile(const std::shared_ptr<Connection>& connection, const proto::Hello& hello);
  void unregister(Connection& connection, const std::string& reason);
  void writesDone(std::size_t count);
  void closeAll(const std::string& reason);
  std::string validateHello(const proto::Hello& hello) const;
};

// One accepted socket. Lives while an async operation holds it.
class TileHub::Impl::Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(Impl& hub, tcp::socket socket)
      : hub_(hub), socket_(std::move(socket)), hello_timer_(hub.io_), peer_(endpointText(socket_)) {}

  void start() {
    boost::system::error_code ignored;
    socket_.set_option(tcp::no_delay(true), ignored);
    hello_timer_.expires_after(kHelloTimeout);
    hello_timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec || self->closed_ || self->tile_ >= 0) return;
      self->close(self->challenged_ ? "no proof of the shared secret within " + std::to_string(kHelloTimeout.count()) +
                                          " s of the challenge"
                                    : "no kHello within " + std::to_string(kHelloTimeout.count()) + " s",
                  true);
    });
    read();
  }

  int tile() const { return tile_; }

  // "tile 2 (127.0.0.1:40000)" or "connection from 127.0.0.1:40000 (no kHello yet)".
  std::string name() const {
    if (tile_ >= 0) return "tile " + std::to_string(tile_) + " (" + peer_ + ")";
    if (challenged_) return "connection from " + peer_ + " (claims tile " + std::to_string(hello_.tile) + ")";
    return "connection from " + peer_ + " (no kHello yet)";
  }

  // `droppable`: a camera the next camera supersedes (write_queue.h).
  void queue(const Frame& frame, bool droppable) {
    if (closed_) return;
    {
      const std::lock_guard<std::mutex> lock(hub_.mutex_);
      ++hub_.pending_writes_;
    }
    const std::size_t dropped = queue_.push(frame, droppable, writing_);
    if (dropped > 0) hub_.writesDone(dropped);
    if (!writing_) write();
  }

  // FIN after the last queued byte; reading goes on until the peer closes.
  void shutdownAfterWrites() {
    shutdown_requested_ = true;
    if (!writing_ && queue_.empty()) shutdownSend();
  }

  // Idempotent. Logs `reason` (as an error when `is_error`), drops the queue.
  void close(const std::string& reason, bool is_error) {
    if (closed_) return;
    closed_ = true;
    const std::shared_ptr<Connection> keep_alive = shared_from_this();  // `all_` may hold the last
    if (!reason.empty()) {
      const std::string line = "closing " + name() + ": " + reason;
      if (is_error) {
        logError(line);
      } else {
        logInfo(line);
      }
    }
    boost::system::error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
    hello_timer_.cancel();
    hub_.writesDone(queue_.size());
    queue_.clear();
    hub_.unregister(*this, reason);
  }

  // Forgets the tile without logging a disconnect (its slot went to a newer
  // connection), then closes.
  void replacedBy(const std::string& newer_peer) {
    close("replaced by a new connection of the same tile from " + newer_peer, false);
  }

  const std::string& peer() const { return peer_; }

 private:
  void read() {
    socket_.async_read_some(asio::buffer(read_buffer_),
                            [self = shared_from_this()](const boost::system::error_code& ec, std::size_t bytes) {
                              self->onRead(ec, bytes);
                            });
  }

  void onRead(const boost::system::error_code& ec, std::size_t bytes) {
    if (closed_) return;
    if (ec) {
      if (ec == asio::error::eof) {
        close("the server closed the connection", false);
      } else if (shutdown_requested_ && ec == asio::error::connection_reset) {
        // A server that exits on kQuit may reset rather than close.
        close("the server closed the connection (reset)", false);
      } else {
        close("read failed: " + ec.message(), true);
      }
      return;
    }
    decoder_.feed(read_buffer_.data(), bytes);
    proto::Message message;
    for (;;) {
      const proto::FrameDecoder::Result result = decoder_.next(message);
      if (result == proto::FrameDecoder::Result::kNeedMore) break;
      if (result == proto::FrameDecoder::Result::kError) {
        close("protocol error: " + decoder_.error(), true);
        return;
      }
      handle(std::move(message));
      if (closed_) return;
    }
    read();
  }

  void handle(proto::Message&& message) {
    const auto received = std::chrono::steady_clock::now();
    if (auto* hello = std::get_if<proto::Hello>(&message)) {
      if (tile_ >= 0 || challenged_) {
        close("protocol error: a second kHello on one connection", true);
        return;
      }
      const std::string refusal = hub_.validateHello(*hello);
      if (!refusal.empty()) {
        close("refused kHello: " + refusal, true);
        return;
      }
      if (hub_.secret_) {  // the tile proves the secret before it joins
        hello_ = *hello;
        challenged_ = true;
        proto::Challenge challenge;
        challenge.client_nonce = client_nonce_ = auth::freshNonce();
        queue(encodeShared(challenge), false);
        return;
      }
      tile_ = static_cast<int>(hello->tile);
      hub_.registerTile(shared_from_this(), *hello);
      return;
    }
    if (auto* proof = std::get_if<proto::TileProof>(&message)) {
      if (!hub_.secret_) {
        close("refused: the tile offers a proof of a shared secret; this client has none (--secret FILE)", true);
        return;
      }
      if (!challenged_ || tile_ >= 0 || proof->tile != hello_.tile) {
        close("protocol error: a tile proof out of turn", true);
        return;
      }
      if (!auth::sameProof(proof->proof, hub_.secret_->tileProof(hello_.tile, client_nonce_, proof->tile_nonce))) {
        close("refused: its proof does not match this client's secret (a wrong key, or a replayed handshake)", true);
        return;
      }
      proto::ClientProof mine;
      mine.proof = hub_.secret_->clientProof(hello_.tile, client_nonce_, proof->tile_nonce);
      queue(encodeShared(mine), false);
      tile_ = static_cast<int>(hello_.tile);
      hub_.registerTile(shared_from_this(), hello_);
      return;
    }
    // An event of this connection's tile, received now.
    const auto event_of = [&](HubEvent::Kind kind) {
      HubEvent event;
      event.kind = kind;
      event.tile = tile_;
      event.received = received;
      return event;
    };
    if (auto* stats = std::get_if<proto::FrameStats>(&message)) {
      if (!checkSender("kFrameStats", stats->tile)) return;
      HubEvent event = event_of(HubEvent::Kind::kFrameStats);
      event.stats = *stats;
      hub_.pushEvent(std::move(event));
      return;
    }
    if (auto* thumbnail = std::get_if<proto::Thumbnail>(&message)) {
      if (!checkSender("kThumbnail", thumbnail->tile)) return;
      HubEvent event = event_of(HubEvent::Kind::kThumbnail);
      event.thumbnail = std::move(*thumbnail);
      hub_.pushEvent(std::move(event));
      return;
    }
    if (auto* bounds = std::get_if<proto::SceneBounds>(&message)) {
      if (!checkSender("kSceneBounds", bounds->tile)) return;
      if (tile_ != 0) {
        close("protocol error: kSceneBounds from tile " + std::to_string(tile_) + "; only tile 0 reports them", true);
        return;
      }
      HubEvent event = event_of(HubEvent::Kind::kSceneBounds);
      event.bounds = *bounds;
      hub_.pushEvent(std::move(event));
      return;
    }
    close(std::string("protocol error: unexpected ") + proto::messageTypeName(proto::typeOfMessage(message)) +
              " (a client->server message) from a tile server",
          true);
  }

  // A server message must follow kHello (and the proof of the secret) and
  // name this connection's tile.
  bool checkSender(const char* type, std::uint32_t message_tile) {
    if (tile_ < 0) {
      close(std::string(challenged_ ? "refused: " : "protocol error: ") + type +
                (challenged_ ? " before proving the shared secret" : " before kHello"),
            true);
      return false;
    }
    if (message_tile != static_cast<std::uint32_t>(tile_)) {
      close(std::string("protocol error: ") + type + " names tile " + std::to_string(message_tile) +
                " on the connection of tile " + std::to_string(tile_),
            true);
      return false;
    }
    return true;
  }

  void write() {
    writing_ = true;
    const Frame frame = queue_.front();
    asio::async_write(socket_, asio::buffer(*frame),
                      [self = shared_from_this(), frame](const boost::system::error_code& ec, std::size_t) {
                        self->onWritten(ec);
                      });
  }

  void onWritten(const boost::system::error_code& ec) {
    writing_ = false;
    if (closed_) return;  // close() already accounted for the queue
    if (ec) {
      close("write failed: " + ec.message(), true);
      return;
    }
    queue_.popFront();
    hub_.writesDone(1);
    if (!queue_.empty()) {
      write();
    } else if (shutdown_requested_) {
      shutdownSend();
    }
  }

  void shutdownSend() {
    boost::system::error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_send, ignored);
  }

  Impl& hub_;
  tcp::socket socket_;
  asio::steady_timer hello_timer_;
  std::string peer_;
  std::array<std::uint8_t, kReadChunkBytes> read_buffer_{};
  proto::FrameDecoder decoder_;
  FrameWriteQueue queue_;
  bool writing_ = false;
  bool shutdown_requested_ = false;
  bool closed_ = false;
  int tile_ = -1;
  // The shared secret's handshake: the hello awaiting a proof, and the
  // challenge it must answer.
  bool challenged_ = false;
  proto::Hello hello_{};
  auth::Nonce client_nonce_{};
};

// ---- Impl ------------------------------------------------------------------

void TileHub::Impl::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
    if (ec) {
      logWarning("accept failed: " + ec.message());
    } else {
      auto connection = std::make_shared<Connection>(*this, std::move(socket));
      all_.insert(connection);
      connection->start();
    }
    accept();
  });
}

void TileHub::Impl::post(std::function<void()> op) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    ++pending_ops_;
  }
  asio::post(io_, [this, op = std::move(op)] {
    op();
    const std::lock_guard<std::mutex> lock(mutex_);
    --pending_ops_;
    changed_.notify_all();
  });
}

void TileHub::Impl::pushEvent(HubEvent event) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto tile = static_cast<std::size_t>(event.tile);
  if (event.kind == HubEvent::Kind::kThumbnail) {
    ++thumbnails_;
    if (queued_thumbnail_[tile] >= 0) {
      events_[static_cast<std::size_t>(queued_thumbnail_[tile])] = std::move(event);
      changed_.notify_all();
      return;
    }
    queued_thumbnail_[tile] = static_cast<int>(events_.size());
  }
  events_.push_back(std::move(event));
  changed_.notify_all();
}

std::string TileHub::Impl::validateHello(const proto::Hello& hello) const {
  const std::uint32_t tile_count = static_cast<std::uint32_t>(wall_.tileCount());
  std::ostringstream why;
  if (hello.tile_count != tile_count) {
    why << "the server's wall has " << hello.tile_count << " tiles, this client's wall '" << wall_.name << "' has "
        << tile_count << " (do the server and the client use the same wall config?)";
  } else if (hello.tile >= tile_count) {
    why << "tile " << hello.tile << " is out of range; valid 0.." << tile_count - 1;
  } else if (hello.tile_width_px != static_cast<std::uint32_t>(wall_.tile_width_px) ||
             hello.tile_height_px != static_cast<std::uint32_t>(wall_.tile_height_px)) {
    why << "tile " << hello.tile << " is " << hello.tile_width_px << "x" << hello.tile_height_px
        << " px, this client's wall '" << wall_.name << "' has " << wall_.tile_width_px << "x" << wall_.tile_height_px
        << " px tiles";
  } else if (hello.thumb_width_px == 0 || hello.thumb_height_px == 0 || hello.thumb_width_px > hello.tile_width_px ||
             hello.thumb_height_px > hello.tile_height_px) {
    why << "thumbnail size " << hello.thumb_width_px << "x" << hello.thumb_height_px
        << " px is invalid; valid 1x1 up to the tile size " << hello.tile_width_px << "x" << hello.tile_height_px;
  }
  return why.str();
}

void TileHub::Impl::registerTile(const std::shared_ptr<Connection>& connection, const proto::Hello& hello) {
  const auto tile = static_cast<std::size_t>(hello.tile);
  std::shared_ptr<Connection> previous = std::move(by_tile_[tile]);
  by_tile_[tile] = connection;
  if (previous) {
    {
      HubEvent event;
      event.kind = HubEvent::Kind::kTileDisconnected;
      event.tile = static_cast<int>(tile);
      event.received = std::chrono::steady_clock::now();
      event.reason = "replaced by a new connection from " + connection->peer();
      pushEvent(std::move(event));
    }
    previous->replacedBy(connection->peer());
  }
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    status_[tile].connected = true;
    status_[tile].hello = hello;
    ++status_[tile].connections;
  }
  logInfo(connection->name() + " connected (thumbnails " + std::to_string(hello.thumb_width_px) + "x" +
          std::to_string(hello.thumb_height_px) + " px)");
  HubEvent event;
  event.kind = HubEvent::Kind::kTileConnected;
  event.tile = static_cast<int>(tile);
  event.received = std::chrono::steady_clock::now();
  event.hello = hello;
  pushEvent(std::move(event));

  proto::Welcome welcome;
  welcome.session = session_;
  welcome.tile_count = static_cast<std::uint32_t>(wall_.tileCount());
  connection->queue(encodeShared(welcome), false);
  if (latest_camera_) connection->queue(latest_camera_, true);
}

void TileHub::Impl::unregister(Connection& connection, const std::string& reason) {
  for (auto it = all_.begin(); it != all_.end(); ++it) {
    if (it->get() == &connection) {
      all_.erase(it);  // the caller keeps `connection` alive
      break;
    }
  }
  const int tile = connection.tile();
  if (tile < 0 || by_tile_[static_cast<std::size_t>(tile)].get() != &connection) return;
  by_tile_[static_cast<std::size_t>(tile)].reset();
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    status_[static_cast<std::size_t>(tile)].connected = false;
  }
  HubEvent event;
  event.kind = HubEvent::Kind::kTileDisconnected;
  event.tile = tile;
  event.received = std::chrono::steady_clock::now();
  event.reason = reason;
  pushEvent(std::move(event));
}

void TileHub::Impl::writesDone(std::size_t count) {
  if (count == 0) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  assert(pending_writes_ >= count);
  pending_writes_ -= count;
  changed_.notify_all();
}

void TileHub::Impl::closeAll(const std::string& reason) {
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  const std::set<std::shared_ptr<Connection>> connections = all_;  // close() edits `all_`
  for (const auto& connection : connections) connection->close(reason, false);
}

// ---- TileHub ---------------------------------------------------------------

TileHub::TileHub(const WallConfig& wall, std::uint64_t session)
    : session_(session), impl_(std::make_unique<Impl>(wall, session)) {}

TileHub::~TileHub() { stop(); }

void TileHub::requireSecret(const auth::SharedSecret* secret) { impl_->secret_ = secret; }

bool TileHub::start(const std::string& bind_address, std::uint16_t port, std::string& error) {
  assert(!impl_->running_ && "TileHub::start() is called once");
  const std::string where = bind_address + ":" + std::to_string(port);
  boost::system::error_code ec;
  const asio::ip::address address = asio::ip::make_address(bind_address, ec);
  if (ec) {
    error = "--bind " + bind_address + " is not an IPv4 or IPv6 address (" + ec.message() + ")";
    return false;
  }
  const tcp::endpoint endpoint(address, port);
  tcp::acceptor& acceptor = impl_->acceptor_;
  if (acceptor.open(endpoint.protocol(), ec) || acceptor.set_option(tcp::acceptor::reuse_address(true), ec) ||
      acceptor.bind(endpoint, ec) || acceptor.listen(asio::socket_base::max_listen_connections, ec)) {
    error = "cannot listen on " + where + ": " + ec.message();
    boost::system::error_code ignored;
    acceptor.close(ignored);
    return false;
  }
  impl_->bound_port_ = acceptor.local_endpoint(ec).port();
  impl_->accept();
  impl_->running_ = true;
  impl_->thread_ = std::thread([impl = impl_.get()] { impl->io_.run(); });
  return true;
}

std::uint16_t TileHub::port() const { return impl_->bound_port_; }

void TileHub::stop() {
  if (!impl_->running_) return;
  impl_->running_ = false;
  Impl* impl = impl_.get();
  asio::post(impl->io_, [impl] { impl->closeAll(""); });
  impl->work_.reset();
  impl->thread_.join();
  impl->by_tile_.assign(impl->by_tile_.size(), nullptr);
  impl->all_.clear();
  const std::lock_guard<std::mutex> lock(impl->mutex_);
  for (TileLinkStatus& status : impl->status_) status.connected = false;
  impl->pending_writes_ = 0;
  impl->pending_ops_ = 0;
  impl->changed_.notify_all();
}

bool TileHub::waitAllConnected(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mutex_);
  return impl_->changed_.wait_for(lock, timeout, [this] {
    for (const TileLinkStatus& status : impl_->status_) {
      if (!status.connected) return false;
    }
    return true;
  });
}

std::vector<int> TileHub::missingTiles() const {
  const std::lock_guard<std::mutex> lock(impl_->mutex_);
  std::vector<int> missing;
  for (std::size_t t = 0; t < impl_->status_.size(); ++t) {
    if (!impl_->status_[t].connected) missing.push_back(static_cast<int>(t));
  }
  return missing;
}

TileLinkStatus TileHub::tileStatus(int tile) const {
  assert(tile >= 0 && static_cast<std::size_t>(tile) < impl_->status_.size());
  const std::lock_guard<std::mutex> lock(impl_->mutex_);
  return impl_->status_[static_cast<std::size_t>(tile)];
}

void TileHub::sendCamera(const proto::CameraMsg& camera) {
  if (!impl_->running_) return;
  Frame frame = encodeShared(camera);
  assert(frame->size() <= proto::kMaxCameraFrameBytes);
  Impl* impl = impl_.get();
  // A camera marked for capture is never dropped: its frame must be drawn.
  const bool droppable = (camera.flags & proto::kCameraCapture) == 0;
  impl->post([impl, frame = std::move(frame), droppable] {
    impl->latest_camera_ = frame;
    for (const auto& connection : impl->by_tile_) {
      if (connection) connection->queue(frame, droppable);
    }
  });
}

void TileHub::sendControl(const proto::Control& control) {
  if (!impl_->running_) return;
  Impl* impl = impl_.get();
  impl->post([impl, frame = encodeShared(control)] {
    for (const auto& connection : impl->by_tile_) {
      if (connection) connection->queue(frame, false);
    }
  });
}

bool TileHub::flush(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mutex_);
  return impl_->changed_.wait_for(lock, timeout,
                                  [this] { return impl_->pending_ops_ == 0 && impl_->pending_writes_ == 0; });
}

bool TileHub::closeGracefully(std::chrono::milliseconds timeout) {
  if (!impl_->running_) return true;
  Impl* impl = impl_.get();
  impl->post([impl] {
    boost::system::error_code ignored;
    impl->acceptor_.close(ignored);
    const std::set<std::shared_ptr<Impl::Connection>> connections = impl->all_;
    for (const auto& connection : connections) {
      if (connection->tile() < 0) {
        connection->close("", false);
      } else {
        connection->shutdownAfterWrites();
      }
    }
  });
  std::unique_lock<std::mutex> lock(impl->mutex_);
  return impl->changed_.wait_for(lock, timeout, [impl] {
    if (impl->pending_ops_ != 0) return false;
    for (const TileLinkStatus& status : impl->status_) {
      if (status.connected) return false;
    }
    return true;
  });
}

bool TileHub::waitEvents(std::vector<HubEvent>& out, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(impl_->mutex_);
  if (!impl_->changed_.wait_for(lock, timeout, [this] { return !impl_->events_.empty(); })) {
    return false;
  }
  for (HubEvent& event : impl_->events_) out.push_back(std::move(event));
  impl_->events_.clear();
  impl_->queued_thumbnail_.assign(impl_->queued_thumbnail_.size(), -1);
  return true;
}

std::uint64_t TileHub::thumbnailsReceived() const {
  const std::lock_guard<std::mutex> lock(impl_->mutex_);
  return impl_->thumbnails_;
}

std::uint64_t sessionNow() {
  const auto since_epoch = std::chrono::system_clock::now().time_since_epoch();
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(since_epoch).count());
}

std::string describeTiles(const WallConfig& wall, const std::vector<int>& tiles) {
  std::ostringstream text;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const int t = tiles[i];
    if (i > 0) text << ", ";
    text << t;
    if (t >= 0 && t < wall.tileCount()) {
      text << " (" << wall.tileLabel(t) << ")";
    }
  }
  return text.str();
}

}  // namespace tessera::client
