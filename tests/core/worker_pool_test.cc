#include "core/worker_pool.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/parallel.h"

namespace mocap {
namespace {

TEST(WorkerPoolTest, RunsEveryIndexOnceOnTheCallerAndTheWorkers) {
  WorkerPool pool(1);
  EXPECT_EQ(pool.NumWorkers(), 1);
  for (int round = 0; round < 200; ++round) {
    std::vector<std::atomic<int>> calls(7);
    pool.Run(7, 2, [&](int i) {
      ++calls[i];
      // Long enough for the worker to wake and take a share.
      volatile double sink = 0;
      for (int k = 0; k < 20000; ++k) sink = sink + k;
    });
    for (int i = 0; i < 7; ++i) EXPECT_EQ(calls[i].load(), 1) << "round " << round << ", index " << i;
  }
  // Over many runs the worker takes part (a share each run is not promised: the caller takes
  // what the worker has not yet woken for).
  std::set<std::thread::id> threads;
  for (int round = 0; round < 50 && threads.size() < 2; ++round) {
    pool.Run(2, 2, [&](int) {
      static std::mutex mutex;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      std::lock_guard<std::mutex> lock(mutex);
      threads.insert(std::this_thread::get_id());
    });
  }
  EXPECT_EQ(threads.size(), 2u);
}

TEST(WorkerPoolTest, OneThreadNestedOrBusyRunsOnTheCaller) {
  WorkerPool pool(1);
  const std::thread::id caller = std::this_thread::get_id();
  pool.Run(4, 1, [&](int) { EXPECT_EQ(std::this_thread::get_id(), caller); });
  // Inside ParallelFor's work the cores are taken: the pool runs the work where it is called.
  ParallelFor(2, 2, [&](int) {
    EXPECT_TRUE(InParallelWork());
    const std::thread::id here = std::this_thread::get_id();
    pool.Run(4, 2, [&](int) { EXPECT_EQ(std::this_thread::get_id(), here); });
  });
  EXPECT_FALSE(InParallelWork());
  // Two callers at once: one holds the pool, the other runs its own work itself; both finish.
  std::atomic<int> total{0};
  std::thread other([&] { pool.Run(100, 2, [&](int) { ++total; }); });
  pool.Run(100, 2, [&](int) { ++total; });
  other.join();
  EXPECT_EQ(total.load(), 200);
}

TEST(WorkerPoolTest, TheFirstExceptionIsRethrownAfterTheOthersStop) {
  WorkerPool pool(1);
  std::atomic<int> calls{0};
  EXPECT_THROW(pool.Run(50, 2,
                        [&](int i) {
                          ++calls;
                          if (i == 3) throw std::runtime_error("piece 3");
                          std::this_thread::sleep_for(std::chrono::milliseconds(1));
                        }),
               std::runtime_error);
  EXPECT_LT(calls.load(), 50);
  // The pool still works afterwards.
  std::atomic<int> after{0};
  pool.Run(10, 2, [&](int) { ++after; });
  EXPECT_EQ(after.load(), 10);
}

TEST(WorkerPoolTest, TheSharedPoolHasAWorkerForEachOtherCore) {
  EXPECT_EQ(WorkerPool::Shared().NumWorkers(), std::max(0, static_cast<int>(std::thread::hardware_concurrency()) - 1));
}

}  // namespace
}  // namespace mocap
