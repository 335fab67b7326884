// The builder's worker threads: tasks run by priority (lower key first, then
// in submission order), and the thread CPU time the build reports per phase.
// Cost: a lock and a heap push per task; no thread is started after the pool.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

namespace tessera::builder {

// Threads: submit() from any thread, tasks included; runAll() and join()
// from a thread that is not one of the pool's workers.
class TaskPool {
 public:
  using Fn = std::function<void()>;
  explicit TaskPool(int threads);
  ~TaskPool() { join(); }
  // Runs what is queued, and what those tasks submit, then stops the
  // workers. The pool stays usable for submit() until it returns.
  void join();
  void submit(std::uint64_t key, Fn fn);
  // Runs task(0) .. task(n - 1) on the workers at the first priority and
  // returns when all have. Not from a worker.
  void runAll(std::size_t n, const std::function<void(std::size_t)>& task);

 private:
  struct Task {
    std::uint64_t key, seq;
    Fn fn;
    bool operator<(const Task& o) const { return key != o.key ? key > o.key : seq > o.seq; }
  };
  void loop();
  std::mutex mutex_;
  std::condition_variable cv_;
  std::priority_queue<Task> queue_;
  std::uint64_t next_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

// Adds the calling thread's CPU time since construction to `into` (an
// atomic double updated by compare-exchange), when destroyed on the same
// thread.
class CpuTimer {
 public:
  explicit CpuTimer(std::atomic<double>& into);
  ~CpuTimer();

 private:
  std::atomic<double>& into_;
  double start_;
};

}  // namespace tessera::builder
