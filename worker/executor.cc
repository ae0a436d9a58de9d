#include "worker/executor.h"

#include <tbb/concurrent_queue.h>

#include <atomic>

#include "absl/strings/str_cat.h"
#include "runner/execute.h"
#include "worker/run_pool.h"

namespace mmrl::worker {

absl::Status ExecuteBatch(std::span<const RunJob> jobs, int threads, const OutcomeSink& sink) {
  if (threads < 1 || threads > kMaxPoolThreads) {
    return absl::InvalidArgumentError(absl::StrCat("threads must be in [1, 256], got ", threads));
  }
  if (jobs.empty()) return absl::OkStatus();

  // Bounded, so that a slow sink holds back the runners instead of letting
  // finished results pile up in memory.
  tbb::concurrent_bounded_queue<RunOutcome> done;
  done.set_capacity(static_cast<std::ptrdiff_t>(4 * threads + 4));
  std::atomic<bool> stop{false};

  // Runs start in the order given (a sweep lists its longest runs first, so
  // that none of them is left to run alone at the end): the pool's `threads`
  // tasks each take the next job until none is left.
  RunPool pool(threads);  // after `done` and `stop`: destroyed first, waiting for every job
  pool.StartEach(jobs.size(), [&](size_t i) {
    RunOutcome out;
    out.run_id = jobs[i].run_id;
    if (stop.load(std::memory_order_relaxed)) {
      out.result = absl::CancelledError("batch stopped");
    } else {
      out.result = runner::ExecuteRun(jobs[i].spec);
      if (out.result.ok()) {
        out.result->run_id = jobs[i].run_id;
        out.result->provenance.threads = threads;
      }
    }
    done.push(std::move(out));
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
    if (!status.ok()) continue;  // drain only, so that the pool's jobs can finish
    status = sink(batch);
    if (!status.ok()) stop.store(true, std::memory_order_relaxed);
  }
  pool.Wait();
  return status;
}

}  // namespace mmrl::worker
