// The look-ahead (prefetch) thread of a dataset tile: iWalk's from-point
// prefetching (seeds/000 ch. 4.5) with the quadratic motion predictor of
// Guthe et al. (seeds/001 sec. 6.3). After each frame the render loop posts
// the camera it drew; the thread predicts the cameras of the next frames,
// runs the selection for each without image-space tests (PLP: what would be
// seen) and replaces the fetcher's prefetch queue with the levels they want
// that are not resident.
//
// Threads: start(), post() and stop() from the render thread; the thread
// itself calls `resident`, Selector (on its own) and
// GeometryFetcher::replacePrefetches().
#pragma once

#include <condition_variable>
#include <mutex>
#include <thread>

#include "dataset/dataset_format.h"
#include "ooc/geometry_fetcher.h"
#include "selection/camera_predictor.h"
#include "selection/selection_view.h"
#include "selection/selector.h"

namespace tessera {

class LookAhead {
 public:
  LookAhead() = default;
  ~LookAhead();  // stop()
  LookAhead(const LookAhead&) = delete;
  LookAhead& operator=(const LookAhead&) = delete;

  // Starts the thread. `selection` is the render loop's selection; cPLP's
  // budget only seeds its tests and it draws everything they find, so for
  // it the thread looks at the whole front, most likely visible first.
  // `resident` says whether a level is in the CPU cache or the GPU arena
  // (called on the thread). The hierarchy and the fetcher must outlive
  // stop().
  void start(const dataset::Hierarchy& hierarchy, const selection::SelectionSettings& selection,
             selection::PredictorKind predictor, int frames_ahead, ooc::GeometryFetcher& fetcher,
             selection::ResidencyFn resident);
  // The camera of the frame just drawn, shown at `time_s`; wakes the thread.
  // Does nothing unless started.
  void post(double time_s, const selection::SelectionView& view);
  // Stops and joins the thread; does nothing unless started.
  void stop();

 private:
  void loop(const dataset::Hierarchy& hierarchy, selection::SelectionSettings selection,
            selection::PredictorKind predictor, int frames_ahead, ooc::GeometryFetcher& fetcher,
            const selection::ResidencyFn& resident);

  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool posted_ = false;                   // a camera came since the thread last looked
  selection::CameraPredictor predictor_;  // guarded by mutex_
  selection::SelectionView last_view_;    // guarded by mutex_
};

}  // namespace tessera
