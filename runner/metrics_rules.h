// What an honest run of a resolved spec may report, for a receiver that did
// not compute the metrics (the farm's coordinator checks every streamed trial
// and snapshot against its lease's rules before buffering them). The rules
// come from the run itself, built by the registry: its declared TrialShape
// (core/run.h), its module count and its agent's declared snapshot kinds,
// plus the spec's trial count, snapshot trials and trace trials. No agent or
// experiment is named here; a new agent brings its rules with its Run.
//
// What is checked, per trial: steps in the shape's range, terminated only if
// the run can terminate, condition in range, reward finite, responsibility
// and likelihood of the declared sizes with values in [0, 1] on the trials
// the spec's recording keeps and empty on the others, the final window's
// reduction on a modular run's last trial only (its first trial, counts that
// fit the window, means in [0, 1]), module_scalars
// empty or one row per module, a trace only on a trace trial, with the
// declared columns and `steps` rows. Per snapshot: a snapshot trial (the
// spec's, or the last), a module of the run (module 0 if non-modular), a
// declared kind with its length. Not checked: the values of named scalars,
// module scalars, traces and snapshots (learned quantities; NaN is stored as
// NULL), nor their names (bounded per lease by the farm's NameTable).
//
// Thread safety: MetricsRules is an immutable value; the functions are pure.
#pragma once

#include <set>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

struct MetricsRules {
  int trials = 0;       // trial numbers are 1..trials
  int num_modules = 0;  // Run::num_modules()
  TrialShape shape;
  std::vector<SnapshotKind> snapshot_kinds;
  std::set<int> snapshot_trials;  // the spec's, and `trials` (ExecuteRun always takes one last)
  std::set<int> trace_trials;
  // What the run keeps of its module rows (runner/recording.h): a trial it
  // does not keep carries none; a modular run's last trial carries its final
  // window's reduction (window_first, num_conditions rows per module).
  v1::Recording recording;
};

// The rules of a spec (resolved or not: it is resolved as MakeRun does).
// Builds the run once (no trial is run). INVALID_ARGUMENT as MakeRun.
absl::StatusOr<MetricsRules> MetricsRulesOf(const v1::RunSpec& spec);

// OK, or INVALID_ARGUMENT naming the trial and the field ("trial 3: steps -7
// outside [0, 100]").
absl::Status CheckTrial(const MetricsRules& rules, const TrialMetrics& trial);
// A run recorded as epochs (recording.trials EPOCHS): OK, or
// INVALID_ARGUMENT naming the epoch and the field, unless `epochs` are the
// run's epochs, as runner/recording.h ReduceToEpochs makes them: trials
// 1..trials cut into epochs of recording.epoch (the last one shorter), per
// epoch conditions ascending in the shape's range, counts that add up to the
// epoch's trials, steps within the trials' range, terminated only if the run
// can terminate, every reward summed and finite.
absl::Status CheckEpochs(const MetricsRules& rules, std::span<const TrialEpoch> epochs);
// OK, or INVALID_ARGUMENT naming the snapshot's trial, module and kind.
absl::Status CheckSnapshot(const MetricsRules& rules, const ModuleSnapshot& snapshot);

}  // namespace mmrl::runner
