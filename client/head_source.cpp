// Head poses from a head path or a non-blocking UDP socket, read when a
// camera is sent (a bridge sending at 100-1000 Hz leaves the socket a few
// datagrams a frame; the kernel's buffer holds far more).
#include "client/head_source.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/wall.h"  // ConfigError

namespace tessera::client {

HeadSource::~HeadSource() {
  if (socket_ >= 0) ::close(socket_);
}

bool HeadSource::open(const ClientOptions& options, std::string& error) {
  if (!options.head_path.empty()) {
    try {
      path_ = HeadPath::load(options.head_path);
    } catch (const ConfigError& e) {
      error = e.what();
      return false;
    }
    path_file_ = options.head_path;
    return true;
  }
  if (options.head_udp.empty()) return true;
  // [HOST:]PORT; loopback unless a host is given.
  std::string host = "127.0.0.1", port = options.head_udp;
  if (const auto colon = options.head_udp.rfind(':'); colon != std::string::npos) {
    host = options.head_udp.substr(0, colon);
    port = options.head_udp.substr(colon + 1);
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  if (const int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    error = "--head-udp " + options.head_udp + ": " + ::gai_strerror(rc);
    return false;
  }
  socket_ = ::socket(found->ai_family, found->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const bool bound = socket_ >= 0 && ::bind(socket_, found->ai_addr, found->ai_addrlen) == 0;
  const int bind_errno = errno;
  ::freeaddrinfo(found);
  if (!bound) {
    error = "--head-udp " + options.head_udp + ": cannot bind: " + std::strerror(bind_errno);
    if (socket_ >= 0) ::close(socket_);
    socket_ = -1;
    return false;
  }
  sockaddr_in local{};
  socklen_t length = sizeof local;
  ::getsockname(socket_, reinterpret_cast<sockaddr*>(&local), &length);
  char text[INET_ADDRSTRLEN] = "?";
  ::inet_ntop(AF_INET, &local.sin_addr, text, sizeof text);
  address_ = std::string(text) + ":" + std::to_string(ntohs(local.sin_port));
  return true;
}

void HeadSource::drain() {
  char buffer[512];
  for (;;) {
    const ssize_t n = ::recv(socket_, buffer, sizeof buffer - 1, 0);
    if (n < 0) return;  // EAGAIN: nothing more; anything else: try again next camera
    buffer[n] = '\0';
    HeadPose pose;
    std::string why;
    if (parseHeadPose(buffer, pose, why)) {
      latest_ = pose;
      ++received_;
    } else {
      ++malformed_;
      last_malformed_ = why;
    }
  }
}

std::optional<HeadPose> HeadSource::at(double t_s) {
  if (path_) return path_->sample(t_s);
  if (socket_ >= 0) drain();
  return latest_;
}

std::string HeadSource::summary() const {
  if (path_) return "head: the head path " + path_file_ + " (" + std::to_string(path_->samples().size()) + " samples)";
  if (socket_ < 0) return "";
  std::string s = "head: " + std::to_string(received_) + " poses received on udp " + address_;
  if (malformed_ > 0) s += ", " + std::to_string(malformed_) + " malformed dropped (the last: " + last_malformed_ + ")";
  if (received_ == 0) s += "; every camera was sent untracked";
  return s;
}

}  // namespace tessera::client
