// A fork-join pool: one condition variable starts the workers of a call,
// tasks are taken from one atomic counter (dynamic load balancing, as
// OpenMP's schedule(dynamic, 1)), one condition variable tells the caller
// when the last worker is done. Cost: two lock round trips a worker and one
// atomic increment a task.
#include "raytrace/thread_pool.h"

#include <cassert>

namespace tessera {

ThreadPool::ThreadPool(int threads) {
  assert(threads >= 1 && "a pool needs at least the calling thread");
  workers_.reserve(static_cast<std::size_t>(threads - 1));
  for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void ThreadPool::takeTasks(int thread) {
  for (int task = next_.fetch_add(1, std::memory_order_relaxed); task < count_;
       task = next_.fetch_add(1, std::memory_order_relaxed)) {
    call_(context_, task, thread);
  }
}

void ThreadPool::runErased(int count, Call call, void* context) {
  if (count <= 0) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    assert(busy_ == 0 && "run() must not be called from inside a task");
    call_ = call;
    context_ = context;
    count_ = count;
    next_.store(0, std::memory_order_relaxed);
    busy_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_.notify_all();
  takeTasks(0);
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [this] { return busy_ == 0; });
}

void ThreadPool::work(int thread) {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    takeTasks(thread);
    std::lock_guard<std::mutex> lock(mutex_);
    if (--busy_ == 0) done_.notify_one();
  }
}

}  // namespace tessera
