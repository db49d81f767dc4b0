#include "core/worker_pool.h"

#include <algorithm>
#include <atomic>

namespace mocap {
namespace {

thread_local bool in_parallel_work = false;

}  // namespace

bool InParallelWork() { return in_parallel_work; }

ParallelWorkScope::ParallelWorkScope() : was_(in_parallel_work) { in_parallel_work = true; }
ParallelWorkScope::~ParallelWorkScope() { in_parallel_work = was_; }

struct WorkerPool::Job {
  const std::function<void(int)>* work = nullptr;
  int count = 0;
  int helpers = 0;   // workers that may join
  int joined = 0;    // workers inside Drain (guarded by the pool's mutex)
  std::atomic<int> next{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;

  void Drain() {
    for (int i = next++; i < count; i = next++) {
      try {
        (*work)(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = count;
      }
    }
  }
};

WorkerPool::WorkerPool(int workers) {
  for (int w = 0; w < workers; ++w) workers_.emplace_back([this] { Work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& worker : workers_) worker.join();
}

WorkerPool& WorkerPool::Shared() {
  static WorkerPool pool(std::max(0, static_cast<int>(std::thread::hardware_concurrency()) - 1));
  return pool;
}

void WorkerPool::Work() {
  const ParallelWorkScope scope;
  unsigned long seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    Job* job = job_;
    if (job == nullptr || job->joined >= job->helpers) continue;
    ++job->joined;
    lock.unlock();
    job->Drain();
    lock.lock();
    if (--job->joined == 0) finished_.notify_all();
  }
}

void WorkerPool::Run(int count, int threads, const std::function<void(int)>& work) {
  if (count <= 0) return;
  const int helpers = std::min({count - 1, NumWorkers(), threads > 0 ? threads - 1 : NumWorkers()});
  std::unique_lock<std::mutex> busy(busy_, std::defer_lock);
  if (helpers <= 0 || InParallelWork() || !busy.try_lock()) {
    for (int i = 0; i < count; ++i) work(i);
    return;
  }
  Job job;
  job.work = &work;
  job.count = count;
  job.helpers = helpers;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &job;
    ++generation_;
  }
  wake_.notify_all();
  {
    const ParallelWorkScope scope;
    job.Drain();
  }
  {
    // No worker joins after this; those inside finish the indices they took.
    std::unique_lock<std::mutex> lock(mutex_);
    job_ = nullptr;
    finished_.wait(lock, [&] { return job.joined == 0; });
  }
  if (job.failure) std::rethrow_exception(job.failure);
}

}  // namespace mocap
