// What executing a run produces: the metrics of every trial and the module
// snapshots taken along the way, collected from the Run interface
// (core/run.h). It lives next to Run rather than in the results store because
// it is the run's output, not a storage format: the run loop
// (runner::ExecuteRun), both executors (worker/) and the farm's wire carry it
// without knowing SQLite, and the store, which depends on core, consumes it.
// Standard library only, like all of core/.
#pragma once

#include <cstdint>
#include <vector>

#include "core/run.h"

namespace mmrl {

// What a finished run produced.
struct RunResult {
  int64_t run_id = 0;  // the run's id as planned (the store's runs.run_id); core never reads it
  std::vector<TrialMetrics> trials;  // trial numbers 1..n, in order
  std::vector<ModuleSnapshot> snapshots;
};

}  // namespace mmrl
