#include "worker/executor.h"

#include <tbb/concurrent_queue.h>

#include <atomic>
#include <chrono>

#include "absl/strings/str_cat.h"
#include "base/cpu_time.h"
#include "runner/execute.h"
#include "worker/run_pool.h"

namespace mmrl::worker {

BatchCpu& BatchCpu::operator+=(const BatchCpu& other) {
  compute_s += other.compute_s;
  handoff_s += other.handoff_s;
  sink_s += other.sink_s;
  writer_s += other.writer_s;
  wall_s += other.wall_s;
  return *this;
}

namespace {

// Adds `seconds` to a nanosecond counter shared by the pool's threads.
void AddNanos(std::atomic<int64_t>& counter, double seconds) {
  counter.fetch_add(static_cast<int64_t>(seconds * 1e9), std::memory_order_relaxed);
}

}  // namespace

absl::Status ExecuteBatch(std::span<const RunJob> jobs, int threads, const OutcomeSink& sink,
                          BatchCpu* cpu) {
  if (threads < 1 || threads > kMaxPoolThreads) {
    return absl::InvalidArgumentError(absl::StrCat("threads must be in [1, 256], got ", threads));
  }
  if (jobs.empty()) return absl::OkStatus();

  // Bounded, so that a slow sink holds back the runners instead of letting
  // finished results pile up in memory.
  tbb::concurrent_bounded_queue<RunOutcome> done;
  done.set_capacity(static_cast<std::ptrdiff_t>(4 * threads + 4));
  std::atomic<bool> stop{false};
  // Outcomes the sink is done with: the pool's threads destroy them before
  // their next run, so that freeing a run's trials (a few vectors per trial)
  // is not the writer's work.
  tbb::concurrent_queue<RunOutcome> spent;
  std::atomic<int64_t> compute_ns{0}, handoff_ns{0};
  const auto wall_start = std::chrono::steady_clock::now();
  const double writer_start = ThreadCpuSeconds();
  double sink_s = 0;

  // Runs start in the order given (a sweep lists its longest runs first, so
  // that none of them is left to run alone at the end): the pool's `threads`
  // tasks each take the next job until none is left.
  // After `done`, `stop` and `spent`: destroyed first, waiting for every job.
  RunPool pool(threads);
  pool.StartEach(jobs.size(), [&](size_t i) {
    const double freeing = ThreadCpuSeconds();
    for (RunOutcome old; spent.try_pop(old);) {
    }
    const double start = ThreadCpuSeconds();
    AddNanos(handoff_ns, start - freeing);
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
    const double computed = ThreadCpuSeconds();
    done.push(std::move(out));
    AddNanos(compute_ns, computed - start);
    AddNanos(handoff_ns, ThreadCpuSeconds() - computed);
  });

  absl::Status status = absl::OkStatus();
  std::vector<RunOutcome> batch;
  for (size_t received = 0; received < jobs.size();) {
    for (RunOutcome& o : batch) spent.push(std::move(o));
    batch.clear();
    RunOutcome first;
    done.pop(first);  // blocks until one run finished
    batch.push_back(std::move(first));
    RunOutcome more;
    while (batch.size() < kMaxSinkBatch && done.try_pop(more)) batch.push_back(std::move(more));
    received += batch.size();
    if (!status.ok()) continue;  // drain only, so that the pool's jobs can finish
    const double sink_start = ThreadCpuSeconds();
    status = sink(batch);
    sink_s += ThreadCpuSeconds() - sink_start;
    if (!status.ok()) stop.store(true, std::memory_order_relaxed);
  }
  pool.Wait();
  batch.clear();  // the last outcomes, and any the pool had no run left to free
  spent.clear();
  if (cpu != nullptr) {
    BatchCpu b;
    b.compute_s = 1e-9 * static_cast<double>(compute_ns.load());
    b.handoff_s = 1e-9 * static_cast<double>(handoff_ns.load());
    b.sink_s = sink_s;
    b.writer_s = ThreadCpuSeconds() - writer_start;
    b.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    *cpu += b;
  }
  return status;
}

}  // namespace mmrl::worker
