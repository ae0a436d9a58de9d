#include "worker/run_pool.h"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <utility>

#include "core/util/check.h"

namespace mmrl::worker {

struct RunPool::Impl {
  explicit Impl(int threads)
      // max_allowed_parallelism counts the threads that join from outside
      // too: `threads` + 1 lets TBB start `threads` workers.
      : parallelism(tbb::global_control::max_allowed_parallelism,
                    std::max<size_t>(static_cast<size_t>(threads) + 1,
                                     static_cast<size_t>(tbb::info::default_concurrency()))),
        arena(threads, /*reserved_for_masters=*/0) {}

  tbb::global_control parallelism;
  tbb::task_arena arena;
  std::mutex mu;
  std::condition_variable idle;
  size_t running = 0;  // jobs enqueued and not yet returned; guarded by mu
};

RunPool::RunPool(int threads) : threads_(threads) {
  MMRL_CHECK(threads >= 1 && threads <= kMaxPoolThreads,
             "RunPool threads must be in [1, 256], got " + std::to_string(threads));
  impl_ = std::make_unique<Impl>(threads);
}

RunPool::~RunPool() { Wait(); }

// What the arena runs for one job (TBB calls it as a const functor).
struct RunPool::Task {
  Impl* impl;
  mutable std::function<void()> job;

  void operator()() const {
    job();
    job = nullptr;  // release what the job holds before Wait() can return
    std::lock_guard<std::mutex> lock(impl->mu);
    // Notified under the lock: once Wait() sees zero the pool may be gone.
    if (--impl->running == 0) impl->idle.notify_all();
  }
};

void RunPool::Enqueue(std::function<void()> job) {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    ++impl_->running;
  }
  impl_->arena.enqueue(Task{impl_.get(), std::move(job)});
}

void RunPool::StartEach(size_t n, std::function<void(size_t)> job) {
  struct Each {
    std::function<void(size_t)> job;
    size_t n;
    std::atomic<size_t> next{0};
  };
  auto each = std::make_shared<Each>();
  each->job = std::move(job);
  each->n = n;
  const size_t tasks = std::min(static_cast<size_t>(threads_), n);
  for (size_t t = 0; t < tasks; ++t) {
    Enqueue([each] {
      for (size_t i; (i = each->next.fetch_add(1, std::memory_order_relaxed)) < each->n;) {
        each->job(i);
      }
    });
  }
}

void RunPool::Wait() {
  std::unique_lock<std::mutex> lock(impl_->mu);
  impl_->idle.wait(lock, [&] { return impl_->running == 0; });
}

}  // namespace mmrl::worker
