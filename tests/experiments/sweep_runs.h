// Shared by the experiment tests: runs a shipped sweep file in-process, on 2
// threads, with the same executor `mmrl run-sweep` uses, and keeps every
// run's results in memory (nothing is written).
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "runner/sweep.h"
#include "worker/executor.h"

namespace mmrl::exptest {

struct SweepRuns {
  std::vector<runner::ExpandedRun> runs;
  std::vector<RunResult> results;  // by index into runs
};

// Runs sweeps/<name>; a bad file or a failed run is a test failure.
inline SweepRuns RunSweepFile(const std::string& name) {
  SweepRuns out;
  auto sweep = runner::ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/" + name);
  EXPECT_TRUE(sweep.ok()) << sweep.status();
  if (!sweep.ok()) return out;
  auto runs = runner::ExpandSweep(*sweep);
  EXPECT_TRUE(runs.ok()) << runs.status();
  if (!runs.ok()) return out;
  out.runs = *runs;
  out.results.resize(out.runs.size());
  std::vector<worker::RunJob> jobs;
  for (size_t i = 0; i < out.runs.size(); ++i) {
    jobs.push_back({static_cast<int64_t>(i), out.runs[i].spec});
  }
  const absl::Status status =
      worker::ExecuteBatch(jobs, 2, [&](std::vector<worker::RunOutcome>& batch) {
        for (auto& o : batch) {
          if (!o.result.ok()) return o.result.status();
          out.results[o.run_id] = std::move(*o.result);
        }
        return absl::OkStatus();
      });
  EXPECT_TRUE(status.ok()) << status;
  return out;
}

}  // namespace mmrl::exptest
