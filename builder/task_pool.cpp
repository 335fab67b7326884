// The builder's worker threads (task_pool.h): one priority queue under one
// lock, workers that wait on it; thread CPU time from CLOCK_THREAD_CPUTIME_ID.
// Cost: O(log tasks) a submission, two clock reads a timed phase.
#include "builder/task_pool.h"

#include <time.h>

namespace tessera::builder {
namespace {

double threadCpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

TaskPool::TaskPool(int threads) {
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { loop(); });
}

void TaskPool::join() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

void TaskPool::submit(std::uint64_t key, Fn fn) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push(Task{key, next_++, std::move(fn)});
  }
  cv_.notify_one();
}

void TaskPool::runAll(std::size_t n, const std::function<void(std::size_t)>& task) {
  std::mutex m;
  std::condition_variable done;
  std::size_t left = n;
  for (std::size_t i = 0; i < n; ++i) {
    submit(0, [&, i] {
      task(i);
      std::lock_guard<std::mutex> lock(m);
      if (--left == 0) done.notify_all();
    });
  }
  std::unique_lock<std::mutex> lock(m);
  done.wait(lock, [&] { return left == 0; });
}

void TaskPool::loop() {
  for (;;) {
    Task t;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      t = queue_.top();
      queue_.pop();
    }
    t.fn();
  }
}

CpuTimer::CpuTimer(std::atomic<double>& into) : into_(into), start_(threadCpuSeconds()) {}

CpuTimer::~CpuTimer() {
  const double d = threadCpuSeconds() - start_;
  double v = into_.load();
  while (!into_.compare_exchange_weak(v, v + d)) {
  }
}

}  // namespace tessera::builder
