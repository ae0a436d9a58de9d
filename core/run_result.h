// What executing a run produces: the metrics of every trial and the module
// snapshots taken along the way, collected from the Run interface
// (core/run.h). It lives next to Run rather than in the results store because
// it is the run's output, not a storage format: the run loop
// (runner::ExecuteRun), both executors (worker/) and the farm's wire carry it
// without knowing SQLite, and the store, which depends on core, consumes it.
// Standard library only, like all of core/.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/run.h"

namespace mmrl {

// The process that executed runs: its build (base/build_info.h), the numerics
// fingerprint of that build (runner/provenance.h) and where it ran. One per
// process, shared by all its runs. Strings are "" when unknown.
struct ProcessProvenance {
  std::string version;     // the project's version, "0.1.0"
  std::string git_commit;  // 40 hex digits
  bool git_dirty = false;  // built from a tree with uncommitted changes
  std::string diff_hash;   // hash of those changes ("" when clean)
  std::string compiler;
  std::string flags;
  std::string eigen, tbb, protobuf, grpc, sqlite;  // library versions
  std::string fingerprint;  // hash of a fixed short run of every registered agent
  std::string host;
  int64_t pid = 0;
};

// Where, by what and when a run was executed: the store's provenance row.
// Filled by the executors, not by core (core never reads it).
struct RunProvenance {
  std::shared_ptr<const ProcessProvenance> process;  // null: unknown (no row is written)
  int threads = 0;                                   // the executing pool's thread count
  int64_t started_unix_ms = 0;                       // wall clock, ms since the Unix epoch
  int64_t finished_unix_ms = 0;
  double duration_s = 0;  // monotonic clock, s
};

// The sums over the trials of one condition in one epoch of a run
// (first_trial..last_trial), what a run recorded as epochs stores instead of
// its trials (config.proto Recording.trials EPOCHS; filled after the trial
// loop by runner/recording.h, never by a Run).
struct TrialEpoch {
  int first_trial = 0;  // 1-based, inclusive
  int last_trial = 0;
  int condition = 0;          // TrialMetrics::condition
  int64_t trials = 0;         // trials of that condition in the epoch, >= 1
  int64_t steps = 0;          // sum of their steps
  double reward = 0;          // sum of their rewards that are not NaN, in trial order
  int64_t reward_trials = 0;  // how many those are
  int64_t terminated = 0;     // how many ended in a terminal state
};

// What a finished run produced.
struct RunResult {
  int64_t run_id = 0;  // the run's id as planned (the store's runs.run_id); core never reads it
  // Trial numbers 1..n, in order; for a run recorded as epochs only its last
  // trial, which carries the final window's reduction (TrialMetrics::window_*).
  std::vector<TrialMetrics> trials;
  // Empty, or (a run recorded as epochs) by (last_trial, condition): the
  // epochs cover trials 1..n.
  std::vector<TrialEpoch> epochs;
  std::vector<ModuleSnapshot> snapshots;
  RunProvenance provenance;
};

}  // namespace mmrl
