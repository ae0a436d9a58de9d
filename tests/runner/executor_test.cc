#include "worker/executor.h"

#include <map>
#include <set>

#include <gtest/gtest.h>

#include "base/cpu_time.h"
#include "runner/sweep.h"

namespace mmrl::worker {
namespace {

std::vector<RunJob> SmallSweep() {
  auto sweep = runner::ParseSweepJson(R"({"name": "t", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}, {"agent": "cql"}, {"agent": "mmrl"}],
      "seeds": 4, "trials": 150, "snapshot_trials": [75]}]})");
  EXPECT_TRUE(sweep.ok());
  auto runs = runner::ExpandSweep(*sweep);
  EXPECT_TRUE(runs.ok());
  std::vector<RunJob> jobs;
  for (size_t i = 0; i < runs->size(); ++i)
    jobs.push_back({static_cast<int64_t>(100 + i), (*runs)[i].spec});
  return jobs;
}

std::map<int64_t, RunResult> RunAll(const std::vector<RunJob>& jobs, int threads) {
  std::map<int64_t, RunResult> out;
  const absl::Status s = ExecuteBatch(jobs, threads, [&](std::vector<RunOutcome>& batch) {
    for (RunOutcome& o : batch) {
      if (!o.result.ok()) return o.result.status();
      EXPECT_EQ(o.result->run_id, o.run_id);
      EXPECT_TRUE(out.emplace(o.run_id, std::move(*o.result)).second) << "run delivered twice";
    }
    return absl::OkStatus();
  });
  EXPECT_TRUE(s.ok()) << s;
  return out;
}

TEST(ExecutorTest, ResultsAreBitIdenticalForAnyThreadCount) {
  const std::vector<RunJob> jobs = SmallSweep();
  const auto one = RunAll(jobs, 1);
  const auto two = RunAll(jobs, 2);
  const auto four = RunAll(jobs, 4);
  ASSERT_EQ(one.size(), jobs.size());
  for (const auto* other : {&two, &four}) {
    ASSERT_EQ(other->size(), jobs.size());
    for (const auto& [id, a] : one) {
      const RunResult& b = other->at(id);
      ASSERT_EQ(a.trials.size(), b.trials.size());
      for (size_t t = 0; t < a.trials.size(); ++t) {
        EXPECT_EQ(a.trials[t].steps, b.trials[t].steps);
        EXPECT_EQ(a.trials[t].reward, b.trials[t].reward);
        EXPECT_EQ(a.trials[t].condition, b.trials[t].condition);
        EXPECT_EQ(a.trials[t].responsibility, b.trials[t].responsibility);
        EXPECT_EQ(a.trials[t].likelihood, b.trials[t].likelihood);
      }
      ASSERT_EQ(a.snapshots.size(), b.snapshots.size());
      for (size_t k = 0; k < a.snapshots.size(); ++k) {
        EXPECT_EQ(a.snapshots[k].values, b.snapshots[k].values);
      }
    }
  }
  // Snapshots after trial 75 and after the last trial.
  const RunResult& mmrl = one.rbegin()->second;
  std::set<int> snapshot_trials;
  for (const ModuleSnapshot& s : mmrl.snapshots) snapshot_trials.insert(s.trial);
  EXPECT_EQ(snapshot_trials, (std::set<int>{75, 150}));
}

TEST(ExecutorTest, SinkErrorStopsTheBatchAndIsReturned) {
  const std::vector<RunJob> jobs = SmallSweep();
  int calls = 0;
  const absl::Status s = ExecuteBatch(jobs, 2, [&](std::vector<RunOutcome>&) {
    ++calls;
    return absl::DataLossError("disk full");
  });
  EXPECT_TRUE(absl::IsDataLoss(s));
  EXPECT_EQ(calls, 1);
}

TEST(ExecutorTest, RejectsBadThreadCounts) {
  const std::vector<RunJob> jobs = SmallSweep();
  auto sink = [](std::vector<RunOutcome>&) { return absl::OkStatus(); };
  EXPECT_TRUE(absl::IsInvalidArgument(ExecuteBatch(jobs, 0, sink)));
  EXPECT_TRUE(absl::IsInvalidArgument(ExecuteBatch(jobs, 1000, sink)));
}

TEST(ExecutorTest, AnInvalidRunIsAFailedOutcomeNotACrash) {
  std::vector<RunJob> jobs = SmallSweep();
  jobs[1].spec.mutable_mmrl();  // a flat-q run with another agent's message
  jobs[1].spec.set_agent("flat-q");
  int failed = 0, ok = 0;
  const absl::Status s = ExecuteBatch(jobs, 2, [&](std::vector<RunOutcome>& batch) {
    for (RunOutcome& o : batch) (o.result.ok() ? ok : failed)++;
    return absl::OkStatus();
  });
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(failed, 1);
  EXPECT_EQ(ok, static_cast<int>(jobs.size()) - 1);
}

// BatchCpu: the runs' CPU is counted on the pool's threads, the sink's on the
// calling thread (within the writer's whole share), and calls add up. The
// sink spins until its own thread's clock moved, so its share cannot be zero.
TEST(ExecutorTest, ReportsTheCpuOfTheRunsAndOfTheSinkApart) {
  const std::vector<RunJob> jobs = SmallSweep();
  BatchCpu cpu;
  size_t delivered = 0;
  auto sink = [&](std::vector<RunOutcome>& batch) {
    delivered += batch.size();
    for (const double start = mmrl::ThreadCpuSeconds(); mmrl::ThreadCpuSeconds() == start;) {
    }
    return absl::OkStatus();
  };
  ASSERT_TRUE(ExecuteBatch(jobs, 2, sink, &cpu).ok());
  EXPECT_EQ(delivered, jobs.size());
  EXPECT_GT(cpu.compute_s, 0);
  EXPECT_GT(cpu.sink_s, 0);
  EXPECT_GE(cpu.writer_s, cpu.sink_s);
  EXPECT_GE(cpu.handoff_s, 0);
  EXPECT_GT(cpu.wall_s, 0);
  const BatchCpu first = cpu;
  ASSERT_TRUE(ExecuteBatch(jobs, 1, sink, &cpu).ok());
  EXPECT_GT(cpu.compute_s, first.compute_s);
  EXPECT_GT(cpu.sink_s, first.sink_s);
  EXPECT_GT(cpu.wall_s, first.wall_s);
  // An empty batch and a refused one add nothing.
  const BatchCpu second = cpu;
  ASSERT_TRUE(ExecuteBatch({}, 2, sink, &cpu).ok());
  EXPECT_TRUE(absl::IsInvalidArgument(ExecuteBatch(jobs, 0, sink, &cpu)));
  EXPECT_EQ(cpu.compute_s, second.compute_s);
  EXPECT_EQ(cpu.wall_s, second.wall_s);
}

// What a sink moves out of its batch and back is handed on intact: the next
// batches still arrive, each run once, with its results (the spent outcomes
// are freed on the pool's threads, not here).
TEST(ExecutorTest, ResultsMovedBackByTheSinkAreReleasedWithoutHarm) {
  const std::vector<RunJob> jobs = SmallSweep();
  std::set<int64_t> seen;
  size_t trials = 0;
  const absl::Status s = ExecuteBatch(jobs, 2, [&](std::vector<RunOutcome>& batch) {
    std::vector<RunResult> taken;
    for (RunOutcome& o : batch) {
      if (!o.result.ok()) return o.result.status();
      EXPECT_TRUE(seen.insert(o.run_id).second);
      taken.push_back(std::move(*o.result));
    }
    for (const RunResult& r : taken) trials += r.trials.size();
    for (size_t k = 0; k < taken.size(); ++k) *batch[k].result = std::move(taken[k]);
    return absl::OkStatus();
  });
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_EQ(seen.size(), jobs.size());
  EXPECT_EQ(trials, 150 * jobs.size());
}

}  // namespace
}  // namespace mmrl::worker
