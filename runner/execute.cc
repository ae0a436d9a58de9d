#include "runner/execute.h"

#include <algorithm>
#include <set>

#include "runner/registry.h"

namespace mmrl::runner {

absl::StatusOr<RunResult> ExecuteRun(const v1::RunSpec& spec,
                                     const std::function<void(int)>& on_trial) {
  absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(spec);
  if (!run.ok()) return run.status();
  const std::set<int> snapshot_at(spec.snapshot_trials().begin(), spec.snapshot_trials().end());
  RunResult result;
  result.trials.resize(spec.trials());
  for (int t = 0; t < spec.trials(); ++t) {
    (*run)->RunTrial(&result.trials[t]);
    const int done = t + 1;
    if (done == spec.trials() || snapshot_at.count(done) > 0) (*run)->Snapshot(&result.snapshots);
    if (on_trial) on_trial(done);
  }
  return result;
}

}  // namespace mmrl::runner
