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

// What a finished run produced.
struct RunResult {
  int64_t run_id = 0;  // the run's id as planned (the store's runs.run_id); core never reads it
  std::vector<TrialMetrics> trials;  // trial numbers 1..n, in order
  std::vector<ModuleSnapshot> snapshots;
  RunProvenance provenance;
};

}  // namespace mmrl
