// The coordinator's scheduling state: which runs are pending, who holds which
// lease until when, under which fencing epoch, and the metrics streamed so far
// for each lease. Pure logic over a Clock; it writes nothing. The coordinator
// persists what the methods report (new epochs, re-queues, failures) through
// its single writer, and calls them under one mutex.
//
// Lease life cycle of a run:
//   pending --Lease--> leased(epoch e, worker w, expiry) --BeginCommit--> committing
//     --FinishCommit(ok)--> done        --FinishCommit(!ok)--> pending
//   leased --expiry (ExpireLeases)--> pending, attempts+1; at max_attempts: failed
//   leased --BeginFail/FinishFail--> failed;   pending|leased --Cancel--> cancelled
// Every lease increments the run's epoch (persisted), so an epoch is never
// handed out twice, also across coordinator restarts. A write is accepted only
// from the current lease: same worker, same epoch, not expired.
//
// Thread safety: none; the caller serialises all calls.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"
#include "server/farm/clock.h"
#include "server/store/results_store.h"

namespace mmrl::farm {

struct SchedulerOptions {
  int64_t lease_ms = 10000;  // a lease expires this long after its grant or last renewal
  int max_attempts = 3;      // expired leases before a run is failed for good, >= 1
};

enum class RunPhase { kPending, kLeased, kCommitting, kDone, kFailed, kCancelled };

struct LeaseGrant {
  int64_t run_id = 0;
  int64_t epoch = 0;
  std::string run_key;
  const v1::RunSpec* spec = nullptr;  // owned by the scheduler; valid until the run is removed
};

// What ExpireLeases decided for one run (to be persisted).
struct Expiry {
  int64_t run_id = 0;
  int attempts = 0;  // expired leases so far, this one included
  bool failed = false;
  std::string error;  // when failed
};

struct SweepProgress {
  int64_t sweep_id = 0;
  std::string name;
  int64_t total = 0, pending = 0, running = 0, done = 0, failed = 0, cancelled = 0;
  int64_t trials_total = 0, trials_done = 0;
  std::vector<std::string> failures;  // up to 10: "run_key: reason"
};

class Scheduler {
 public:
  Scheduler(const Clock* clock, SchedulerOptions options);

  const SchedulerOptions& options() const { return options_; }

  // Adds a stored sweep and its runs (done/failed/cancelled ones count in the
  // progress; pending ones are queued). A 'running' row is treated as pending
  // (its lease died with the previous coordinator). `specs[i]` is rows[i]'s
  // parsed configuration (unused for finished runs).
  void AddSweep(const store::SweepRow& sweep, const std::vector<store::RunRow>& rows,
                std::vector<v1::RunSpec> specs);
  bool HasSweep(const std::string& name) const;
  std::optional<int64_t> SweepId(const std::string& name) const;

  // A new worker id; `name` is for messages only.
  std::string RegisterWorker(const std::string& name);
  bool KnowsWorker(const std::string& worker_id) const;
  // Workers heard from within one lease time.
  int64_t LiveWorkers() const;

  // Leases up to max_runs pending runs to a worker (oldest first).
  std::vector<LeaseGrant> Lease(const std::string& worker_id, int max_runs);
  // Undoes a Lease whose persistence failed: the runs go back to the queue front.
  void UndoLease(const std::vector<LeaseGrant>& grants);

  // OK if (run_id, epoch) is worker_id's current, unexpired lease; otherwise
  // FAILED_PRECONDITION saying why (NOT_FOUND for an unknown run).
  absl::Status CheckLease(const std::string& worker_id, int64_t run_id, int64_t epoch) const;

  // Buffers streamed trials of a lease. Trials must continue the buffer
  // (first_trial == buffered + 1), or restart it (first_trial == 1, a resent
  // stream), and not exceed the run's trial count: INVALID_ARGUMENT otherwise.
  absl::Status AppendMetrics(const std::string& worker_id, int64_t run_id, int64_t epoch,
                             std::vector<TrialMetrics> trials,
                             std::vector<ModuleSnapshot> snapshots);

  // Takes the buffered results of a complete lease for committing; the run
  // is 'committing' (it cannot expire) until FinishCommit.
  absl::StatusOr<RunResult> BeginCommit(const std::string& worker_id, int64_t run_id,
                                        int64_t epoch);
  void FinishCommit(int64_t run_id, bool committed);

  // A worker reports that the run failed (the run returned an error).
  absl::Status BeginFail(const std::string& worker_id, int64_t run_id, int64_t epoch);
  void FinishFail(int64_t run_id, bool recorded, const std::string& reason);

  // Renews the worker's listed leases; returns the listed runs that it no
  // longer holds.
  std::vector<int64_t> Heartbeat(const std::string& worker_id,
                                 const std::vector<std::pair<int64_t, int64_t>>& held);

  // Re-queues (or fails, at max_attempts) every lease that has expired.
  std::vector<Expiry> ExpireLeases();

  // Cancels the pending and leased runs of a sweep; returns how many.
  int64_t Cancel(int64_t sweep_id);

  std::vector<SweepProgress> Progress() const;
  std::optional<SweepProgress> Progress(int64_t sweep_id) const;
  // True when no run of any sweep is pending, leased or committing.
  bool Idle() const;

  std::optional<RunPhase> PhaseOf(int64_t run_id) const;
  int64_t EpochOf(int64_t run_id) const;

 private:
  struct RunState {
    int64_t sweep_id = 0;
    std::string run_key;
    int trials = 0;
    v1::RunSpec spec;
    RunPhase phase = RunPhase::kPending;
    int64_t epoch = 0;
    int attempts = 0;
    std::string worker_id;
    int64_t expires_ms = 0;
    std::string error;
    std::vector<TrialMetrics> buffer;
    std::vector<ModuleSnapshot> snapshots;
  };
  struct SweepState {
    std::string name;
    std::vector<int64_t> run_ids;
  };
  struct WorkerState {
    std::string name;
    int64_t last_seen_ms = 0;
  };

  void Touch(const std::string& worker_id);

  const Clock* clock_;
  SchedulerOptions options_;
  std::string incarnation_;  // distinguishes worker ids across coordinator restarts
  int64_t next_worker_ = 1;
  std::unordered_map<int64_t, RunState> runs_;
  std::map<int64_t, SweepState> sweeps_;
  std::map<std::string, int64_t> sweep_by_name_;
  std::unordered_map<std::string, WorkerState> workers_;
  std::deque<int64_t> queue_;  // pending run ids (stale entries skipped on pop)
};

}  // namespace mmrl::farm
