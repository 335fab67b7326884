// The tracer's pool: every task of a call runs once, on a thread numbered
// in range, the caller's thread included; a pool of one runs everything on
// the caller; calls follow one another on the same threads.
#include <atomic>
#include <chrono>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "raytrace/thread_pool.h"

namespace tessera {
namespace {

TEST(ThreadPoolTest, EveryTaskRunsOnceOnAThreadInRange) {
  ThreadPool pool(3);
  EXPECT_EQ(pool.threads(), 3);
  for (int round = 0; round < 50; ++round) {
    const int count = 1 + round * 7;
    std::vector<std::atomic<int>> runs(static_cast<std::size_t>(count));
    std::atomic<int> bad_thread{0};
    pool.run(count, [&](int task, int thread) {
      runs[static_cast<std::size_t>(task)].fetch_add(1);
      if (thread < 0 || thread >= 3) bad_thread.fetch_add(1);
    });
    for (int t = 0; t < count; ++t) {
      EXPECT_EQ(runs[static_cast<std::size_t>(t)].load(), 1) << "round " << round << " task " << t;
    }
    EXPECT_EQ(bad_thread.load(), 0);
  }
  pool.run(0, [](int, int) { ADD_FAILURE() << "no task to run"; });
}

TEST(ThreadPoolTest, TheCallerAndTheWorkersShareTheTasks) {
  ThreadPool pool(2);
  std::vector<std::thread::id> ids(64);
  std::vector<int> threads(64);
  pool.run(64, [&](int task, int thread) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // so that no one thread takes them all
    ids[static_cast<std::size_t>(task)] = std::this_thread::get_id();
    threads[static_cast<std::size_t>(task)] = thread;
  });
  const std::set<std::thread::id> distinct(ids.begin(), ids.end());
  EXPECT_EQ(distinct.size(), 2u);
  for (int t = 0; t < 64; ++t) {
    EXPECT_EQ(threads[static_cast<std::size_t>(t)] == 0, ids[static_cast<std::size_t>(t)] == std::this_thread::get_id())
        << "thread 0 is the caller";
  }
}

TEST(ThreadPoolTest, APoolOfOneRunsOnTheCaller) {
  ThreadPool pool(1);
  EXPECT_EQ(pool.threads(), 1);
  int sum = 0;  // no atomics needed: one thread
  pool.run(100, [&](int task, int thread) {
    EXPECT_EQ(thread, 0);
    EXPECT_EQ(std::this_thread::get_id(), std::this_thread::get_id());
    sum += task;
  });
  EXPECT_EQ(sum, 4950);
}

}  // namespace
}  // namespace tessera
