// A run pool: `threads` TBB threads that run jobs, the one place where
// mmrl-farm sets up TBB. ExecuteBatch (`mmrl run-sweep`, the benches) and the
// farm worker (mmrl-worker, `mmrl local`) run their runs on one.
//
//   Enqueue(job) / StartEach(n, job) -> tbb::task_arena(threads, 0) -> Wait()
//
// The enqueuing thread never joins the arena, so no slot is reserved for it
// (task_arena reserves one by default: a 2-thread pool then ran one job at a
// time), and a tbb::global_control lets TBB start `threads` workers even where
// that exceeds its default pool (one thread fewer than the cores). The
// global_control is process-wide; where several pools live at once, TBB
// applies the smallest of their limits, which is never below its default.
//
// Thread safety: Enqueue, StartEach and Wait may be called from any thread;
// jobs run on the pool's threads and must not throw. Destroying the pool
// waits for every job.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>

namespace mmrl::worker {

inline constexpr int kMaxPoolThreads = 256;

class RunPool {
 public:
  // `threads` in [1, kMaxPoolThreads] (checked: callers validate user input).
  explicit RunPool(int threads);
  ~RunPool();  // Wait()s
  RunPool(const RunPool&) = delete;
  RunPool& operator=(const RunPool&) = delete;

  int threads() const { return threads_; }

  // Starts `job` on a thread of the pool and returns at once. Jobs enqueued
  // one by one start in roughly, not strictly, the order given.
  void Enqueue(std::function<void()> job);

  // Starts job(0) ... job(n - 1), each exactly once, and returns at once:
  // min(threads, n) tasks each take the next index until none is left, so the
  // jobs start in index order (a parallel_for would split the range, and one
  // thread could start the first job last). Wait() for them to finish.
  void StartEach(size_t n, std::function<void(size_t)> job);

  // Blocks until every job enqueued or started so far has returned.
  void Wait();

 private:
  struct Impl;  // the global_control, the arena and the count of running jobs
  struct Task;  // one enqueued job
  const int threads_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmrl::worker
