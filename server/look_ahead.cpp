// The look-ahead thread (look_ahead.h). Cost per posted camera, on its own
// thread: one selection without image-space tests per predicted frame
// (O(nodes visited) each), then one replacement of the prefetch queue.
#include "server/look_ahead.h"

#include <unordered_set>
#include <utility>
#include <vector>

namespace tessera {

LookAhead::~LookAhead() { stop(); }

void LookAhead::start(const dataset::Hierarchy& hierarchy, const selection::SelectionSettings& selection,
                      selection::PredictorKind predictor, int frames_ahead, ooc::GeometryFetcher& fetcher,
                      selection::ResidencyFn resident) {
  thread_ =
      std::thread([this, &hierarchy, selection, predictor, frames_ahead, &fetcher, resident = std::move(resident)] {
        loop(hierarchy, selection, predictor, frames_ahead, fetcher, resident);
      });
}

void LookAhead::post(double time_s, const selection::SelectionView& view) {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    predictor_.add({time_s, view.camera});
    last_view_ = view;
    posted_ = true;
  }
  cv_.notify_one();
}

void LookAhead::stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LookAhead::loop(const dataset::Hierarchy& hierarchy, selection::SelectionSettings s,
                     selection::PredictorKind predictor, int frames_ahead, ooc::GeometryFetcher& fetcher,
                     const selection::ResidencyFn& resident) {
  selection::Selector ahead(hierarchy);
  // What would be seen, without image-space tests.
  if (s.visibility == selection::VisibilityMode::kConservative) s.triangle_budget = 0;
  s.visibility = selection::VisibilityMode::kApproximate;
  std::vector<ooc::LevelKey> keys;
  std::unordered_set<std::uint64_t> seen;
  for (;;) {
    std::vector<selection::CameraSample> predicted;
    selection::SelectionView view;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || posted_; });
      if (stop_) return;
      posted_ = false;
      predicted = predictor_.predict(predictor, frames_ahead);
      view = last_view_;
    }
    keys.clear();
    seen.clear();
    for (const selection::CameraSample& sample : predicted) {
      view.camera = sample.camera;
      ahead.begin(view, s, resident);
      for (const selection::FetchRequest& r : ahead.fetchRequests()) {
        const ooc::LevelKey key{r.node, static_cast<std::uint32_t>(r.level)};
        if (seen.insert(key.packed()).second) keys.push_back(key);
      }
    }
    fetcher.replacePrefetches(keys);
  }
}

}  // namespace tessera
