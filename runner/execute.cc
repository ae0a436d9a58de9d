#include "runner/execute.h"

#include <algorithm>
#include <chrono>
#include <set>

#include "runner/provenance.h"
#include "runner/recording.h"
#include "runner/registry.h"

namespace mmrl::runner {
namespace {

int64_t UnixMillis() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

absl::StatusOr<RunResult> ExecuteRun(const v1::RunSpec& spec,
                                     const std::function<void(int)>& on_trial) {
  RunResult result;
  // Before the clock starts: the first call computes the fingerprint.
  result.provenance.process = ThisProcess();
  result.provenance.started_unix_ms = UnixMillis();
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(spec);
  if (!run.ok()) return run.status();
  const std::set<int> snapshot_at(spec.snapshot_trials().begin(), spec.snapshot_trials().end());
  result.trials.resize(spec.trials());
  for (int t = 0; t < spec.trials(); ++t) {
    (*run)->RunTrial(&result.trials[t]);
    const int done = t + 1;
    if (done == spec.trials() || snapshot_at.count(done) > 0) (*run)->Snapshot(&result.snapshots);
    if (on_trial) on_trial(done);
  }
  // On the compute thread: the final window's reduction, and only the module
  // rows the spec's recording keeps from here on (the store, the farm's wire).
  ApplyRecording(spec.recording(), (*run)->trial_shape().num_conditions, &result);
  result.provenance.finished_unix_ms = UnixMillis();
  result.provenance.duration_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.provenance.threads = 1;  // the caller that runs several at once says how many
  return result;
}

}  // namespace mmrl::runner
