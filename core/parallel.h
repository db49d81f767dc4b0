// Running independent pieces of work on several threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/worker_pool.h"

namespace mocap {

// Calls work(i) for every i in [0, count) on `threads` threads (0: one per core), handing out
// indices one at a time. The first exception thrown by any call is rethrown here after all
// threads have stopped; the remaining indices are then skipped. With more than one thread, every
// thread (the caller too) counts as in parallel work (InParallelWork) until the calls return.
template <typename Work>
void ParallelFor(int count, int threads, Work work) {
  const int num_threads = std::max(1, std::min(count, threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency())));
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto run = [&]() {
    std::optional<ParallelWorkScope> scope;
    if (num_threads > 1) scope.emplace();
    for (int i = next++; i < count; i = next++) {
      try {
        work(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = count;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < num_threads; ++t) pool.emplace_back(run);
  run();
  for (std::thread& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace mocap
