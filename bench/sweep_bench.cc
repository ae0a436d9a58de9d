// Wall time of a whole sweep (default sweeps/figure2.json) executed in-process
// with 1 and with 2 threads, with results discarded (compute only) and with
// results committed to a fresh SQLite database (the `mmrl run-sweep` path).
// Prints the times and the speed-ups, measured in one run, and where the CPU
// went with SQLite (worker/executor.h BatchCpu: the runs on the pool threads,
// the writer on the calling thread, each from its thread's own CPU clock).
// On 2 cores, 2 threads can be at most 2 max(C, W) / (C + W) times faster
// than 1 (C the runs' CPU, W the writer's): 1.8x needs W <= C / 9.
//
// usage: sweep_bench [SWEEP.json] [DB_DIR]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "bench/bench_clock.h"
#include "runner/sweep.h"
#include "server/store/results_store.h"
#include "server/store/sweep_plan.h"
#include "server/store/wal_checkpointer.h"
#include "worker/executor.h"

using mmrl::bench::Clock;
using mmrl::bench::Seconds;

int main(int argc, char** argv) {
  using namespace mmrl;
  const std::string path =
      argc > 1 ? argv[1] : std::string(MMRL_SOURCE_DIR) + "/sweeps/figure2.json";
  const std::string dir = argc > 2 ? argv[2] : std::filesystem::temp_directory_path().string();
  auto sweep = runner::ReadSweepFile(path);
  if (!sweep.ok()) {
    std::fprintf(stderr, "%s\n", sweep.status().ToString().c_str());
    return 1;
  }
  auto plan = store::SweepPlan::Expand(*sweep);
  if (!plan.ok()) {
    std::fprintf(stderr, "%s\n", plan.status().ToString().c_str());
    return 1;
  }
  std::vector<worker::RunJob> jobs;
  for (size_t i = 0; i < plan->runs().size(); ++i)
    jobs.push_back({static_cast<int64_t>(i + 1), plan->runs()[i].spec});

  double compute[3] = {}, stored[3] = {};
  worker::BatchCpu cpu[3];
  double checkpoint_cpu[3] = {};
  long long trials = 0;
  for (int threads : {1, 2}) {
    trials = 0;
    auto t0 = Clock::now();
    absl::Status s =
        worker::ExecuteBatch(jobs, threads, [&](std::vector<worker::RunOutcome>& batch) {
          for (auto& o : batch) {
            if (!o.result.ok()) return o.result.status();
            // A run recorded as epochs keeps its last trial alone.
            trials += o.result->epochs.empty() ? static_cast<long long>(o.result->trials.size())
                                               : o.result->epochs.back().last_trial;
          }
          return absl::OkStatus();
        });
    compute[threads] = Seconds(t0);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 1;
    }

    const std::string db_path = dir + "/sweep_bench_" + std::to_string(threads) + ".db";
    std::filesystem::remove(db_path);
    std::filesystem::remove(db_path + "-wal");
    std::filesystem::remove(db_path + "-shm");
    t0 = Clock::now();
    auto db = store::ResultsStore::Open(db_path);
    auto recorded =
        db.ok() ? store::RecordPlan(**db, *plan) : absl::StatusOr<store::RecordedPlan>(db.status());
    if (!recorded.ok()) {
      std::fprintf(stderr, "%s\n", recorded.status().ToString().c_str());
      return 1;
    }
    // As `mmrl run-sweep`: checkpoints on a thread of their own.
    auto checkpointer = store::WalCheckpointer::Start(db_path);
    if (!checkpointer.ok()) {
      std::fprintf(stderr, "%s\n", checkpointer.status().ToString().c_str());
      return 1;
    }
    (*db)->DelegateCheckpoints(checkpointer->get());
    std::vector<worker::RunJob> db_jobs;
    for (size_t i : recorded->ToDo())
      db_jobs.push_back({recorded->rows[i].run_id, plan->runs()[recorded->plan_index[i]].spec});
    s = worker::ExecuteBatch(
        db_jobs, threads,
        [&](std::vector<worker::RunOutcome>& batch) {
          std::vector<RunResult> ok;
          for (auto& o : batch) {
            if (!o.result.ok()) return o.result.status();
            ok.push_back(std::move(*o.result));
          }
          absl::Status committed = (*db)->CommitRuns(ok);
          // Back, to be freed on the pool's threads (as `mmrl run-sweep`).
          for (size_t k = 0; k < ok.size(); ++k) *batch[k].result = std::move(ok[k]);
          return committed;
        },
        &cpu[threads]);
    db->reset();  // before the checkpointer it delegates to
    checkpoint_cpu[threads] = (*checkpointer)->cpu_seconds();
    checkpointer->reset();
    stored[threads] = Seconds(t0);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 1;
    }
  }
  std::printf("sweep %s: %zu runs, %lld trials\n", plan->name().c_str(), jobs.size(), trials);
  std::printf("compute only : 1 thread %.3f s, 2 threads %.3f s, speed-up %.2fx\n", compute[1],
              compute[2], compute[1] / compute[2]);
  std::printf("with SQLite  : 1 thread %.3f s, 2 threads %.3f s, speed-up %.2fx\n", stored[1],
              stored[2], stored[1] / stored[2]);
  for (int threads : {1, 2}) {
    const worker::BatchCpu& c = cpu[threads];
    std::printf(
        "cpu, %d thread(s): runs %.3f s, writer %.3f s (%.1f%% of the runs; CommitRuns %.3f s), "
        "hand-off %.3f s, WAL checkpoints %.3f s\n",
        threads, c.compute_s, c.writer_s, 100 * c.writer_s / c.compute_s, c.sink_s, c.handoff_s,
        checkpoint_cpu[threads]);
  }
  const worker::BatchCpu& c = cpu[2];
  std::printf(
      "bound on 2 cores: 2 threads at most %.2fx faster than 1\n",
      2 * std::max(c.compute_s, c.writer_s) / (c.compute_s + c.writer_s + checkpoint_cpu[2]));
  return 0;
}
