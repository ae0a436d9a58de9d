// A farm worker: registers with a coordinator, leases runs, executes them
// concurrently and reports their metrics back. Stateless: everything it
// holds is a lease, and a lost lease only costs the run's recomputation.
//
//   LeaseRuns (batched) -> RunPool(threads) (worker/run_pool.h), one job per run
//     (runner::ExecuteRun, the same code as `mmrl run`: results are bit-identical)
//   -> BoundedQueue (capacity = runs held, so a task never blocks on it)
//   -> network thread: StreamMetrics (many trials per message), then one
//      CompleteRun / FailRun per group of finished runs
//   heartbeat thread: renews the held leases every heartbeat_ms, learns of lost ones
//
// No TBB task touches the network. Transient RPC failures (the coordinator
// restarting, UNAVAILABLE, DEADLINE_EXCEEDED) are retried with exponential
// backoff, which ends early when the channel reconnects; an unknown-worker
// answer (the coordinator restarted) makes it register again and drop its
// now-invalid leases. A coordinator that answers but cannot take work (its
// store cannot write: LeaseRuns says `degraded`, or RESOURCE_EXHAUSTED) is
// waited out, never a reason to return; a run whose commit is refused
// (ok = false) is dropped, the coordinator re-leases or keeps it. When *stop becomes true it
// leases nothing more, stops registering and backing off at once, waits up to
// stop_grace_ms for the runs still running, reports what finished (one try
// per call once the grace is over) and returns; runs it could not finish or
// report are left to lease expiry.
//
// Thread safety: Run() once, from one thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"

namespace grpc {
class Channel;
}  // namespace grpc

namespace mmrl::worker {

struct FarmWorkerOptions {
  int threads = 1;                 // RunPool size: runs at once, 1..256
  int max_leased = 0;              // runs held at once (leased, running or reporting); 0: threads
  std::string name;                // shown by the coordinator; default "host:pid"
  std::string token;               // shared token; empty: none
  int trials_per_message = 8192;   // rows per StreamMetrics message, about
  int64_t rpc_timeout_ms = 30000;  // deadline of every call; after *stop, at most 5000
  int64_t max_backoff_ms = 2000;   // backoff cap after failed calls
  // Give up after this long without a successful call (ms): lease nothing
  // more, and return the last failure once the held runs are done with; a
  // report that fails past it is dropped. 0: never.
  int64_t give_up_after_ms = 0;
  const std::atomic<bool>* stop = nullptr;  // set to stop (see above); polled every <= 20 ms
  // After *stop, how long to wait for the runs still running (ms); -1: until
  // they finish. Past it RunFarmWorker returns without them: their pool
  // threads keep running (the pool is leaked), so the caller must then end the
  // process (stats->runs_abandoned > 0 says so).
  int64_t stop_grace_ms = -1;
};

struct FarmWorkerStats {
  int64_t runs_completed = 0;  // acknowledged as committed
  int64_t runs_failed = 0;     // reported as failed and recorded
  int64_t runs_rejected = 0;   // results refused (lost lease)
  int64_t trials_sent = 0;     // trials rows streamed (a run recorded as epochs sends one)
  int64_t runs_abandoned = 0;  // unfinished or unreported at the stop grace: left to lease expiry
  double compute_s = 0;        // CPU time of the pool threads in the runs finished, s
};

// Runs until options.stop is set (or the coordinator is unreachable for
// give_up_after_ms); a stop before the first registration returns OK. FAILED_PRECONDITION /
// UNAUTHENTICATED / INVALID_ARGUMENT from Register (version skew, wrong token) are returned at
// once.
absl::Status RunFarmWorker(std::shared_ptr<grpc::Channel> channel, const FarmWorkerOptions& options,
                           FarmWorkerStats* stats = nullptr);

}  // namespace mmrl::worker
