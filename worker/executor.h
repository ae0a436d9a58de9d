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
// What the sink leaves in `batch` is destroyed on the pool's threads before
// their next run (the last batches on the calling thread): a sink that moves
// results out should move them back once it is done with them, so that
// freeing them is not the writer's work.
using OutcomeSink = std::function<absl::Status(std::vector<RunOutcome>& batch)>;

// Maximum number of outcomes handed to the sink in one call.
inline constexpr size_t kMaxSinkBatch = 64;

// Where one ExecuteBatch's CPU time went, by thread, from each thread's own
// CPU clock (CLOCK_THREAD_CPUTIME_ID): the runs on the pool's threads against
// the sink (the store writer) on the calling thread. On C cores the batch
// cannot take less wall time than (compute_s + writer_s) / C, nor less than
// writer_s: the writer is one thread. `mmrl run-sweep` prints it.
struct BatchCpu {
  double compute_s = 0;  // pool threads inside runner::ExecuteRun, every run summed
  double handoff_s = 0;  // pool threads queueing outcomes and freeing spent ones
  double sink_s = 0;     // the calling thread inside the sink
  double writer_s = 0;   // the calling thread over the whole call: sink_s + taking outcomes
  double wall_s = 0;
  BatchCpu& operator+=(const BatchCpu& other);
};

// Runs all jobs on `threads` threads (1..256). Returns OK when every outcome
// was accepted by the sink (a failed run is an outcome, not an error). When
// `cpu` is given, the batch's CPU times are added to it.
absl::Status ExecuteBatch(std::span<const RunJob> jobs, int threads, const OutcomeSink& sink,
                          BatchCpu* cpu = nullptr);

}  // namespace mmrl::worker
