// A fixed set of threads that share out the tasks of one call: run(count,
// fn) calls fn(task, thread) once for every task in 0..count-1, the tasks
// taken in order by whichever thread is free, and returns when all have
// returned. The calling thread works too (thread 0), so a pool of N threads
// starts N - 1 of its own and a pool of 1 runs everything on the caller.
//
// Threads: run() and threads() may be called from one thread at a time (the
// pool's owner); fn runs on the owner's thread and on the pool's, at once,
// and must not call run() again.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace tessera {

class ThreadPool {
 public:
  // threads >= 1, the caller included.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // fn(int task, int thread): thread in 0..threads()-1, the same for all
  // tasks one thread runs in this call (per-thread scratch may be indexed by
  // it). Allocates nothing.
  template <typename Fn>
  void run(int count, Fn&& fn) {
    runErased(
        count, [](void* context, int task, int thread) { (*static_cast<Fn*>(context))(task, thread); }, &fn);
  }

 private:
  using Call = void (*)(void* context, int task, int thread);

  void runErased(int count, Call call, void* context);
  void work(int thread);
  void takeTasks(int thread);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  std::uint64_t generation_ = 0;  // one a run(); workers wait for the next
  int busy_ = 0;                  // workers still inside the current run()
  bool stop_ = false;
  Call call_ = nullptr;
  void* context_ = nullptr;
  int count_ = 0;
  std::atomic<int> next_{0};  // the next task to take
};

}  // namespace tessera
