// The GL thread of the visibility coefficients (iWalk, 000 ch. 3.2): each
// leaf's coverage proxy drawn from 20 directions at 64x64 as the workers
// queue them (visibility_coefficients.h). Cost: 20 draws of the proxy a leaf.
#include <mutex>

#include "builder/builder.h"

namespace tessera::builder {

void Builder::visibilityLoop() {
  for (;;) {
    VisibilityJob job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      visibility_cv_.wait(lock, [&] { return visibility_stop_ || failed_ || !visibility_jobs_.empty(); });
      if (visibility_stop_ || failed_) return;
      job = std::move(visibility_jobs_.front());
      visibility_jobs_.pop_front();
    }
    VisibilityCoefficients v;
    v.fill(255);  // until measured: never cull on it
    bool measured = false;
    {
      CpuTimer timer(visibility_seconds_);
      measured = visibility_.compute(job.mesh, job.node->box, v);
    }
    drawn_triangles_ += job.mesh.triangleCount();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job.node->visibility = v;
      job.node->visibility_measured = measured;
      job.node->visibility_ready = true;
      results_bytes_ -= meshBytes(job.mesh);
      admitFrontier();
    }
    cv_.notify_all();
  }
}

void Builder::joinVisibility() {
  if (visibility_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      visibility_stop_ = true;
    }
    visibility_cv_.notify_all();
    visibility_thread_.join();
  }
}

}  // namespace tessera::builder
