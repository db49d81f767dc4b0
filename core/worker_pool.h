// A few threads kept for work split into pieces many times a second: a pose fit evaluates its
// cost about forty times a frame, half a millisecond each, and starting threads for each call
// (as ParallelFor does, for longer work) costs about what splitting it saves.
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace mocap {

class WorkerPool {
 public:
  // `workers` threads beside the caller.
  explicit WorkerPool(int workers);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // The process's pool: a worker for each core but the caller's.
  static WorkerPool& Shared();

  // Calls work(i) for every i in [0, count), the caller taking part, on up to `threads` threads
  // (0: the caller and every worker), and returns when all calls have returned. Runs them on the
  // caller alone when `threads` is 1, when called from inside ParallelFor or from a worker (the
  // cores are taken), or while another caller's work holds the pool. The first exception thrown
  // is rethrown after all calls have stopped; the remaining indices are then skipped.
  void Run(int count, int threads, const std::function<void(int)>& work);

  int NumWorkers() const { return static_cast<int>(workers_.size()); }

 private:
  struct Job;
  void Work();

  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  std::mutex busy_;  // held by the caller whose work the pool runs
  Job* job_ = nullptr;
  unsigned long generation_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

// The indices [first, last) of piece `piece` of `pieces` even shares of [0, count): fixed
// pieces whose sums are added in order give the same result on any number of threads.
inline std::pair<int, int> EvenShare(int count, int piece, int pieces) {
  return {piece * count / pieces, (piece + 1) * count / pieces};
}

// True on a thread that runs a share of ParallelFor's or a WorkerPool's work (and on
// ParallelFor's caller while it waits for its threads): work split further there would only
// queue for the same cores.
bool InParallelWork();

// Marks the current thread as running parallel work for its lifetime (ParallelFor's threads).
class ParallelWorkScope {
 public:
  ParallelWorkScope();
  ~ParallelWorkScope();
  ParallelWorkScope(const ParallelWorkScope&) = delete;
  ParallelWorkScope& operator=(const ParallelWorkScope&) = delete;

 private:
  bool was_;
};

}  // namespace mocap
