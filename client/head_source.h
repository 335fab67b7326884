// Where the tracked viewer's head comes from: a recorded head path
// (--head-path, sampled at each camera's path time), a live UDP socket that
// a tracker bridge sends poses to (--head-udp; the latest pose goes with
// each camera), or nowhere. The servers move every tile's frustum with it
// (common/wall.h, eyeCamera()).
//
// A datagram is one pose as text, "x y z" or "x y z qw qx qy qz" in the wall
// file's frame (common/head_path.h, parseHeadPose()); one that is not is
// counted and dropped. Debian packages no VRPN; a few lines of a tracker's
// own SDK that print poses to a UDP socket are all a bridge needs.
//
// Thread: the caller's (the player's or the interactive loop's).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "client/client_options.h"
#include "common/head_path.h"

namespace tessera::client {

class HeadSource {
 public:
  HeadSource() = default;
  ~HeadSource();
  HeadSource(const HeadSource&) = delete;
  HeadSource& operator=(const HeadSource&) = delete;

  // Loads the head path or binds the socket the options name. False with
  // `error` naming the file or the address and the reason.
  bool open(const ClientOptions& options, std::string& error);
  bool active() const { return path_.has_value() || socket_ >= 0; }
  // The head for the camera of time t_s (the path's time; interactive:
  // seconds since the start). None when untracked, or before the first pose.
  std::optional<HeadPose> at(double t_s);
  // For the log at the end: what came from where; empty when inactive.
  std::string summary() const;
  // The UDP address bound (HOST:PORT, the port the system chose for 0).
  const std::string& address() const { return address_; }

 private:
  void drain();

  std::optional<HeadPath> path_;
  std::string path_file_;
  int socket_ = -1;
  std::string address_;
  std::optional<HeadPose> latest_;
  std::uint64_t received_ = 0, malformed_ = 0;
  std::string last_malformed_;
};

}  // namespace tessera::client
