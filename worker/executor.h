// Runs a batch of independent runs concurrently on an explicit number of
// threads, and hands every finished run to a sink on the calling thread.
//
//   jobs -> RunPool(threads) (worker/run_pool.h: `threads` tasks take the
//        runs in the order given) -> bounded queue -> calling thread
//        -> sink (e.g. the results-store writer)
//
// Each run is a pure function of its spec, so outcomes do not depend on the
// thread count; only their completion order does, and the sink receives each
// outcome with its run id. The sink runs on the calling thread only, so it may
// own a single-threaded resource such as a ResultsStore connection. The
// in-process `mmrl run-sweep` and the benches use this; the farm worker runs
// on a RunPool of its own.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::worker {

struct RunJob {
  int64_t run_id = 0;
  v1::RunSpec spec;  // resolved
};

struct RunOutcome {
  int64_t run_id = 0;
  absl::StatusOr<RunResult> result;  // result->run_id == run_id when ok
};

// Receives finished runs, several at a time when they complete together (so a
// store can commit them in one transaction). A non-OK status stops the batch:
// runs not yet started are skipped, and ExecuteBatch returns that status.
using OutcomeSink = std::function<absl::Status(std::vector<RunOutcome>& batch)>;

// Maximum number of outcomes handed to the sink in one call.
inline constexpr size_t kMaxSinkBatch = 64;

// Runs all jobs on `threads` threads (1..256). Returns OK when every outcome
// was accepted by the sink (a failed run is an outcome, not an error).
absl::Status ExecuteBatch(std::span<const RunJob> jobs, int threads, const OutcomeSink& sink);

}  // namespace mmrl::worker
