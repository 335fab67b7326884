// Headless camera-path playback. Lockstep: camera k+1 leaves once every tile
// reported a frame with seq >= k+1's predecessor, so the wall never skips a
// camera; realtime: camera k leaves at t0 + k/rate on the steady clock. A
// mosaic falls due when every tile reported a frame that is a multiple of
// --mosaic-every and is written once the tiles' thumbnails caught up (or
// after a short grace: servers drop thumbnails when their link is busy).
#include "client/player.h"

#include <algorithm>
#include <cstdio>
#include <set>

#include "client/client_log.h"
#include "client/path_frames.h"
#include "client/stop_signal.h"
#include "image_io/image_io.h"

namespace tessera::client {

namespace {

constexpr std::chrono::milliseconds kMosaicGrace{500};
constexpr std::chrono::milliseconds kFinalThumbnailWait{2000};
constexpr std::chrono::milliseconds kPumpSlice{50};
constexpr std::chrono::seconds kProgressEvery{5};
constexpr std::chrono::seconds kReminderEvery{10};

}  // namespace

std::string mosaicPath(const std::string& out_dir, std::uint64_t frame) {
  char name[48];
  std::snprintf(name, sizeof name, "mosaic_%06llu.png", static_cast<unsigned long long>(frame));
  return out_dir + "/" + name;
}

std::string outageMosaicPath(const std::string& out_dir, std::uint64_t outage) {
  return out_dir + "/outage_" + std::to_string(outage) + ".png";
}

HeadlessPlayer::HeadlessPlayer(const ClientOptions& options, const WallConfig& wall, const CameraPath& path,
                               std::string path_name, DepthRange depth, TileHub& hub, WallMonitor& monitor)
    : options_(options),
      wall_(wall),
      path_(path),
      path_name_(std::move(path_name)),
      depth_(depth),
      hub_(hub),
      monitor_(monitor) {}

PlaybackResult HeadlessPlayer::run() {
  const int frame_count = pathFrameCount(path_, options_.rate_hz, options_.max_frames);
  const bool lockstep = options_.pace == Pace::kLockstep;
  char rate[32];
  std::snprintf(rate, sizeof rate, "%g", options_.rate_hz);
  char depth[64];
  std::snprintf(depth, sizeof depth, "depth %.3g .. %.3g m", depth_.near_m, depth_.far_m);
  logInfo("playing " + std::to_string(frame_count) + " frames of " + path_name_ + " at " + rate + " Hz, " +
          (lockstep ? "lockstep" : "realtime") + ", " + depth);

  // Events that arrived while the tiles connected (their kHellos) come first.
  pumpUntil(Clock::now());
  const Clock::time_point start = Clock::now();
  monitor_.setPlaybackStart(start);
  last_progress_ = start;
  // Where the camera rests (--rest-s): after --rest-at's frames, else the last.
  std::set<int> rests_at(options_.rest_at.begin(), options_.rest_at.end());
  if (rests_at.empty()) rests_at.insert(frame_count - 1);
  if (options_.rest_s > 0.0 && *rests_at.rbegin() >= frame_count) {
    logWarning("--rest-at frame " + std::to_string(*rests_at.rbegin()) + " is past the last frame played (" +
               std::to_string(frame_count - 1) + "): the camera does not rest there");
  }
  // Realtime playback: cameras are due on this schedule, which a rest delays.
  Clock::time_point schedule = start;

  bool stalled = false;
  for (int k = 0; k < frame_count && !stalled; ++k) {
    if (!lockstep) {
      const auto due =
          schedule + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(k / options_.rate_hz));
      while (Clock::now() < due && !stopRequested()) pumpUntil(due);
      if (stopRequested()) {
        interrupted_ = true;
        break;
      }
    }
    proto::CameraMsg camera;
    camera.seq = pathFrameSeq(k);
    camera.flags = pathFrameFlags(k, frame_count, options_.capture_frames, options_.capture_last);
    camera.camera = pathFrameCamera(path_, k, options_.rate_hz, depth_.near_m, depth_.far_m);
    if (heads_) camera.head = heads_->at(pathFrameTime(path_, k, options_.rate_hz));
    monitor_.setSentSeq(camera.seq);
    hub_.sendCamera(camera);
    ++result_.cameras_sent;
    if (lockstep) stalled = !waitForSeq(camera.seq, "the next camera");
    pumpUntil(Clock::now());
    logProgress(k + 1, frame_count);
    if (options_.rest_s > 0.0 && k + 1 < frame_count && rests_at.count(k) && !stalled) {
      const Clock::time_point rest_start = Clock::now();
      stalled = !waitForSeq(camera.seq, "the camera that rests");
      if (!stalled) rest(k, camera.seq);
      schedule += Clock::now() - rest_start;
    }
  }

  if (interrupted_) stalled = true;
  const std::uint64_t last_seq = pathFrameSeq(frame_count - 1);
  if (!stalled) stalled = !waitForSeq(last_seq, "the last camera");
  if (!stalled) {
    // The last frame's thumbnails follow its stats; give them a moment.
    const Clock::time_point deadline = Clock::now() + kFinalThumbnailWait;
    while (!monitor_.tilesWithThumbnailBelowSeq(last_seq).empty() && Clock::now() < deadline) {
      pumpUntil(deadline);
    }
    if (options_.rest_s > 0.0 && rests_at.count(frame_count - 1)) rest(frame_count - 1, last_seq);
  }
  writeDueMosaics(true);
  if (monitor_.anyFrame()) {
    writeMosaic(monitor_.lastFrame());
  } else {
    logWarning("no tile drew a frame; no final mosaic written");
  }
  result_.elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (interrupted_) {
    logWarning("interrupted: stopping playback");
    result_.status = "interrupted";
  } else if (result_.lost) {
    result_.status = "lost";
  } else if (stalled) {
    result_.status = "stalled";
  }
  return result_;
}

void HeadlessPlayer::rest(int frame, std::uint64_t seq) {
  char text[160];
  std::snprintf(text, sizeof text, "the camera rests after frame %d: waiting up to %g s for the wall's exact image",
                frame, options_.rest_s);
  logInfo(text);
  RestOutcome& outcome = result_.rests.emplace_back();
  outcome.frame = frame;
  outcome.seq = seq;
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.rest_s));
  while (!monitor_.exactAfterS(seq) && Clock::now() < deadline && !stopRequested()) pumpUntil(deadline);
  outcome.exact_after_s = monitor_.exactAfterS(seq);
  if (!outcome.exact_after_s) {
    std::snprintf(text, sizeof text, "no exact image within %g s of rest (--rest-s)", options_.rest_s);
    logWarning(text);
    return;
  }
  std::snprintf(text, sizeof text, "the wall drew the exact image %.2f s after camera %llu", *outcome.exact_after_s,
                static_cast<unsigned long long>(seq));
  logInfo(text);
  // The exact frame's thumbnails follow its stats.
  const Clock::time_point thumbnails = Clock::now() + kMosaicGrace;
  while (Clock::now() < thumbnails) pumpUntil(thumbnails);
}

void HeadlessPlayer::pumpUntil(Clock::time_point deadline) {
  std::vector<HubEvent> events;
  const auto now = Clock::now();
  const auto wait = deadline > now
                        ? std::min(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now), kPumpSlice)
                        : std::chrono::milliseconds(0);
  hub_.waitEvents(events, wait);
  for (const HubEvent& event : events) monitor_.apply(event);
  writeOutageMosaic();
  scheduleMosaics();
  writeDueMosaics(false);
}

bool HeadlessPlayer::waitForSeq(std::uint64_t seq, const char* what) {
  const auto stall_timeout =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.stall_timeout_s));
  const auto reconnect_timeout =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.reconnect_timeout_s));
  // The stall clock runs only while the wall is whole: a missing tile is
  // waited for under --reconnect-timeout instead.
  Clock::time_point deadline = Clock::now() + stall_timeout;
  Clock::time_point last_reminder = Clock::now();
  while (!monitor_.tilesBelowSeq(seq).empty()) {
    if (stopRequested()) {
      interrupted_ = true;
      return false;
    }
    const Clock::time_point now = Clock::now();
    if (const auto missing_since = monitor_.missingSince()) {
      deadline = now + stall_timeout;
      std::vector<int> missing;
      for (int t = 0; t < wall_.tileCount(); ++t) {
        if (!monitor_.connected(t)) missing.push_back(t);
      }
      const double away_s = std::chrono::duration<double>(now - *missing_since).count();
      char text[160];
      if (now - *missing_since >= reconnect_timeout) {
        std::snprintf(text, sizeof text, " did not come back within %g s (--reconnect-timeout); giving up",
                      options_.reconnect_timeout_s);
        logError("tiles " + describeTiles(wall_, missing) + text + " while waiting for " + what);
        result_.lost = true;
        return false;
      }
      if (now - last_reminder >= kReminderEvery && !missing.empty()) {
        last_reminder = now;
        std::snprintf(text, sizeof text, " (missing for %.0f s; the run gives up after %g s)", away_s,
                      options_.reconnect_timeout_s);
        logInfo("still waiting for tiles " + describeTiles(wall_, missing) + " to come back" + text);
      }
      pumpUntil(std::min(now + kPumpSlice, *missing_since + reconnect_timeout));
      continue;
    }
    if (now >= deadline) {
      std::string tiles;
      for (int t : monitor_.tilesBelowSeq(seq)) {
        if (!tiles.empty()) tiles += ", ";
        tiles += describeTiles(wall_, {t});
        tiles += monitor_.connected(t) ? " [connected, last seq " + std::to_string(monitor_.reportedSeq(t)) + "]"
                                       : " [disconnected]";
      }
      char seconds[32];
      std::snprintf(seconds, sizeof seconds, "%g", options_.stall_timeout_s);
      logError(std::string("tiles stopped answering: no frame with camera seq ") + std::to_string(seq) + " after " +
               seconds + " s (--stall-timeout), waiting for " + what + ": " + tiles);
      return false;
    }
    pumpUntil(deadline);
  }
  return true;
}

void HeadlessPlayer::scheduleMosaics() {
  const std::vector<std::uint64_t> frames = monitor_.takeCompletedFrames();
  if (options_.mosaic_every <= 0) return;
  for (std::uint64_t frame : frames) {
    if (frame % static_cast<std::uint64_t>(options_.mosaic_every) == 0) {
      pending_mosaics_.push_back({frame, Clock::now()});
    }
  }
}

void HeadlessPlayer::writeDueMosaics(bool force) {
  while (!pending_mosaics_.empty()) {
    const PendingMosaic pending = pending_mosaics_.front();
    bool thumbnails_caught_up = true;
    for (int t = 0; t < wall_.tileCount(); ++t) {
      const Mosaic& mosaic = monitor_.mosaic();
      if (!mosaic.hasThumbnail(t) || mosaic.thumbnailFrame(t) < pending.frame) {
        thumbnails_caught_up = false;
      }
    }
    const bool due =
        force || thumbnails_caught_up || pending_mosaics_.size() > 1 || Clock::now() - pending.since >= kMosaicGrace;
    if (!due) return;
    pending_mosaics_.pop_front();
    writeMosaic(pending.frame);
  }
}

namespace {
constexpr int kMosaicMinWidthPx = 960;
}  // namespace

void HeadlessPlayer::writeMosaic(std::uint64_t frame) { writeMosaicFile(mosaicPath(options_.out_dir, frame)); }

void HeadlessPlayer::writeOutageMosaic() {
  const auto since = monitor_.missingSince();
  if (!since || monitor_.outages() <= outage_mosaics_) return;
  outage_mosaics_ = monitor_.outages();
  const std::string path = outageMosaicPath(options_.out_dir, outage_mosaics_);
  writeMosaicFile(path);
  logInfo("wrote " + path + ": the wall with its missing tiles marked");
}

void HeadlessPlayer::writeMosaicFile(const std::string& path) {
  std::string error;
  // Small thumbnails are enlarged (nearest) to at least kMosaicMinWidthPx, so
  // the labels stay legible next to the pictures.
  const int width = std::max(1, monitor_.mosaic().layout().width);
  const int zoom = std::clamp((kMosaicMinWidthPx + width - 1) / width, 1, 8);
  if (!writeImage(path, monitor_.composeMosaic(zoom), error)) {
    logError("cannot write mosaic " + path + ": " + error);
    result_.output_failed = true;
    return;
  }
  if (std::find(result_.mosaics.begin(), result_.mosaics.end(), path) == result_.mosaics.end()) {
    result_.mosaics.push_back(path);
  }
}

void HeadlessPlayer::logProgress(int sent, int total) {
  const Clock::time_point now = Clock::now();
  if (now - last_progress_ < kProgressEvery && sent != total) return;
  last_progress_ = now;
  logInfo("sent " + std::to_string(sent) + "/" + std::to_string(total) + " cameras; wall at frame " +
          std::to_string(monitor_.lastFrame()) +
          (monitor_.tilesBelowSeq(static_cast<std::uint64_t>(sent)).empty() ? "" : " (some tiles behind)"));
}

}  // namespace tessera::client
