#include "worker/executor.h"

#include <atomic>
#include <thread>

#include <tbb/concurrent_queue.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include "absl/strings/str_cat.h"
#include "runner/execute.h"

namespace mmrl::worker {

absl::Status ExecuteBatch(std::span<const RunJob> jobs, int threads, const OutcomeSink& sink) {
  if (threads < 1 || threads > 256) {
    return absl::InvalidArgumentError(absl::StrCat("threads must be in [1, 256], got ", threads));
  }
  if (jobs.empty()) return absl::OkStatus();

  // Bounded, so that a slow sink holds back the runners instead of letting
  // finished results pile up in memory.
  tbb::concurrent_bounded_queue<RunOutcome> done;
  done.set_capacity(static_cast<std::ptrdiff_t>(4 * threads + 4));
  std::atomic<bool> stop{false};

  // Runs start in the order given (a sweep lists its longest runs first, so
  // that none of them is left to run alone at the end): `threads` tasks each
  // take the next job until none is left. A parallel_for would split the
  // range, and one thread could start the longest run last.
  std::atomic<size_t> next{0};
  std::thread producer([&] {
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::task_group group;
      for (int t = 0; t < threads; ++t) {
        group.run([&] {
          for (size_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < jobs.size();) {
            RunOutcome out;
            out.run_id = jobs[i].run_id;
            if (stop.load(std::memory_order_relaxed)) {
              out.result = absl::CancelledError("batch stopped");
            } else {
              out.result = runner::ExecuteRun(jobs[i].spec);
              if (out.result.ok()) out.result->run_id = jobs[i].run_id;
            }
            done.push(std::move(out));
          }
        });
      }
      group.wait();
    });
  });

  absl::Status status = absl::OkStatus();
  std::vector<RunOutcome> batch;
  for (size_t received = 0; received < jobs.size();) {
    batch.clear();
    RunOutcome first;
    done.pop(first);  // blocks until one run finished
    batch.push_back(std::move(first));
    RunOutcome more;
    while (batch.size() < kMaxSinkBatch && done.try_pop(more)) batch.push_back(std::move(more));
    received += batch.size();
    if (!status.ok()) continue;  // drain only, so that the producer can finish
    status = sink(batch);
    if (!status.ok()) stop.store(true, std::memory_order_relaxed);
  }
  producer.join();
  return status;
}

}  // namespace mmrl::worker
