// Synthetic results databases for the report's benchmark and tests: runs with
// the store's real schema and real resolved configurations, but trials drawn
// from simple learning-curve models instead of running the agents (a
// 1000-run x 5000-trial database takes ~1 minute to write instead of hours to
// compute). Written through ResultsStore like a real sweep (the pendulum values
// rounded to the decimals they are given with). Never used for the report of a
// real sweep.
//
// Hunting runs: steps per trial decay from ~40 towards an agent-specific floor
// (flat-q ~21, cql ~14, mmrl ~4.3) with noise; modular agents get 4 modules
// whose likelihoods favour one prey kind each, and MMRL runs get 'value' and
// 'prediction' snapshots after the last trial.
// Pendulum runs (with_pendulum): experiment "pendulum", agents mlqc (modules
// 2/4/8) and actor-critic, in the store's schema: trials.upright_time,
// module_metrics 'a21', 'model' snapshots and one per-step trace.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/status.h"

namespace mmrl::bench {

struct SyntheticOptions {
  std::string sweep_name = "synthetic";
  int runs = 30;          // hunting runs, cycling through agents and parameter values
  int trials = 5000;      // per hunting run
  int param_values = 1;   // distinct values of eta per agent (> 1: a sensitivity sweep)
  int pendulum_runs = 0;  // extra pendulum runs (0: none)
  int pendulum_trials = 100;
  uint64_t seed = 1;
};

// Writes a fresh database at `path` (which must not exist).
absl::Status WriteSyntheticStore(const std::string& path, const SyntheticOptions& options);

}  // namespace mmrl::bench
