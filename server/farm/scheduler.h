// The coordinator's scheduling state: which runs are pending, who holds which
// lease until when, under which fencing epoch, and the metrics streamed so far
// for each lease. Pure logic over a Clock; it writes nothing. The coordinator
// persists what the methods report (new epochs, re-queues, failures) through
// its single writer, and calls them under one mutex.
//
// Lease life cycle of a run:
//   pending --Lease--> leased(epoch e, worker w, expiry) --BeginCommit--> committing
//     --FinishCommit(ok)--> done
//     --FinishCommit(the run's data failed)--> pending, attempts+1; at max_attempts: failed
//     --FinishCommit(the store cannot write)--> committing, parked (degraded; retried by the probe)
//   leased --expiry (ExpireLeases)--> pending, attempts+1; at max_attempts: failed
//   leased --BeginFail/FinishFail--> failed;   pending|leased --Cancel--> cancelled
//   failed|cancelled --Requeue (mmrl resume, retry)--> pending, attempts 0
//
// Degraded: a write that failed because the store cannot write at all
// (store::WriteFailure::kStore: disk full, I/O error, read-only...) blames no
// run; it puts the scheduler in the degraded state, where Lease() grants
// nothing. Every degraded_probe_ms TakeProbe() hands out the parked commits
// to retry (or none: then a small probe write); the first write that succeeds
// ends the degraded state (LeaveDegraded).
// Every lease increments the run's epoch (persisted), so an epoch is never
// handed out twice, also across coordinator restarts. A write is accepted only
// from the current lease: same worker, same epoch, not expired.
//
// What one worker can make the coordinator hold is bounded: it holds at most
// LeaseCap() leases at once (leased or committing), each lease buffers at most
// its run's trials, and each lease interns at most kMaxNamesPerRun metric names
// (server/farm/codec.h) in a table of its own, dropped when the lease ends.
// The bytes a lease buffers (trials, module rows, named scalars, traces and
// snapshots together, as codec.h's BufferedBytes counts them) are bounded by
// max_run_bytes, and the sum over a worker's leases by max_worker_bytes;
// every streamed trial and snapshot is checked against its run's
// runner::MetricsRules (runner/metrics_rules.h: the run's experiment, agent
// and spec) before it is buffered.
//
// Thread safety: none; the caller serialises all calls.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"
#include "runner/metrics_rules.h"
#include "server/farm/clock.h"
#include "server/farm/codec.h"
#include "server/store/results_store.h"

namespace mmrl::farm {

struct SchedulerOptions {
  int64_t lease_ms = 10000;  // a lease expires this long after its grant or last renewal
  int max_attempts = 3;  // expired leases or failed commits before a run is failed for good, >= 1
  // A worker holds at most max(threads, 1) * leases_per_thread leases at once
  // (`threads` as it registered). 2: one run running and one more per thread,
  // prefetched or being reported, so that no thread waits for a round trip;
  // more buys nothing for runs of seconds (the paper's) and starves the other
  // workers. >= 1.
  int leases_per_thread = 2;
  // ... and never more than this, whatever `threads` it claims (the worker
  // reports its threads itself): bounds the runs, and so the buffered trials,
  // one worker id can hold. 256 binds only past 128 threads. 1..4096 (a
  // Heartbeat renews at most 4096). mmrl-coordinator --max-leases-per-worker.
  int max_leases_per_worker = 256;
  // While degraded, how often the store is probed (a parked commit retried,
  // or a small write) and how long a worker is told to wait before asking for
  // runs again (ms). 1 s: recovery within a second of space returning, for a
  // few failed writes per second at most.
  int64_t degraded_probe_ms = 1000;
  // The most one lease may buffer, in codec.h's BufferedBytes (a message that
  // would take its run past it is refused, RESOURCE_EXHAUSTED). The paper's
  // largest run buffers 2.33 MB (figure3: MMRL, 10 000 hunting trials with
  // snapshots; figure4-6's MLQC(8) with its trace 0.35 MB, figure7's 1 000-
  // trial actor-critic 0.24 MB; `budget_probe sizes sweeps/*.json`); 24 MiB
  // is ~10.8x that. mmrl-coordinator --max-run-bytes, 1 MiB..16 GiB.
  int64_t max_run_bytes = int64_t{24} << 20;
  // The most all leases of one worker may buffer together. An honest worker
  // buffers at most the runs it reports together, within its leases: a
  // 10-thread worker (20 leases) of the paper's largest run buffers 47 MB
  // (x10: 466 MB), and a worker at the 256-lease cap, all of them runs of the
  // largest many-run sweep (robustness, 1.49 MB), 381 MB. 512 MiB holds both,
  // and bounds what one worker id costs the coordinator.
  // mmrl-coordinator --max-worker-bytes, 1 MiB..64 GiB.
  int64_t max_worker_bytes = int64_t{512} << 20;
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

// What FinishCommit or FinishFail decided for one run (to be logged, and
// persisted: kRetry and kFailed as ExpireLeases' Expiry are).
struct CommitVerdict {
  enum class Kind {
    kIgnored,   // not a committing run: nothing changed
    kDone,      // committed (FinishCommit) or recorded as failed (FinishFail)
    kRetry,     // the run's data failed: attempts+1, pending again
    kFailed,    // ... at max_attempts: failed for good with `error`
    kParked,    // the store cannot write: not blamed, result kept for the probe
    kRequeued,  // not attempted, or the store cannot write and there is no result
                // to keep: pending again, no attempt counted
  };
  Kind kind = Kind::kIgnored;
  int64_t run_id = 0;
  std::string run_key;
  std::string worker;  // "<worker id> (<name>)" of the lease that wrote
  int64_t epoch = 0;
  int attempts = 0;               // kRetry, kFailed: failed leases so far, this one included
  std::string cause;              // the store's error (not OK)
  std::string error;              // kFailed: the reason persisted with the run
  bool entered_degraded = false;  // this failure began the degraded state
  bool left_degraded = false;     // this commit ended it ...
  int64_t degraded_ms = 0;        // ... which had lasted this long
};

// A commit that failed because the store could not write, kept to be retried.
struct ParkedCommit {
  int64_t run_id = 0;
  std::shared_ptr<const RunResult> result;
  std::shared_ptr<const NameTable> names;  // what result's metric names point into
};

// The degraded state: since when (Clock ms) and why.
struct DegradedState {
  std::string cause;
  int64_t since_ms = 0;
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
  // parsed configuration (unused for finished runs). For a sweep already
  // held (one that grew: store/sweep_plan.h) only the rows it does not hold
  // are added; the ones it holds keep their state.
  void AddSweep(const store::SweepRow& sweep, const std::vector<store::RunRow>& rows,
                std::vector<v1::RunSpec> specs);
  bool HasSweep(const std::string& name) const;
  std::optional<int64_t> SweepId(const std::string& name) const;

  // A new worker id; `name` is for messages only, `threads` (as the worker
  // says) sets its LeaseCap. `build` (null: unknown, an older worker) and
  // `threads` are the provenance of the runs it commits (WorkerProvenance).
  std::string RegisterWorker(const std::string& name, int threads,
                             std::shared_ptr<const ProcessProvenance> build = nullptr);
  // The provenance of a run the worker commits, without timing: its build and
  // threads (process null for an unknown worker or one that sent no build).
  RunProvenance WorkerProvenance(const std::string& worker_id) const;
  bool KnowsWorker(const std::string& worker_id) const;
  // The most leases the worker may hold at once: min(max(threads, 1) *
  // leases_per_thread, max_leases_per_worker); 0 for an unknown worker.
  int LeaseCap(const std::string& worker_id) const;
  // The leases it holds now (leased or committing).
  int LeasesHeld(const std::string& worker_id) const;
  // Workers heard from within one lease time.
  int64_t LiveWorkers() const;

  // Leases up to max_runs pending runs to a worker (oldest first), and never
  // more than its LeaseCap() minus what it holds (none when it is full, none
  // while degraded). Version fence: a sweep is bound to the numerics
  // fingerprint of the worker that leased its first run (or, after a
  // restart, of its first committed run: BindSweep); a worker with another
  // fingerprint (or none) is leased none of its runs, and when that leaves it
  // nothing, *refused (if given) says why, naming both builds. Runs skipped
  // so keep their place in the queue.
  std::vector<LeaseGrant> Lease(const std::string& worker_id, int max_runs,
                                std::string* refused = nullptr);
  // Binds a sweep to the build that executed its first run (from the store's
  // provenance: Coordinator::Load, SubmitSweep); a no-op for an unknown
  // sweep or an empty fingerprint.
  void BindSweep(int64_t sweep_id, const ProcessProvenance& first);
  // The fingerprint a sweep is bound to; "" when unbound.
  std::string SweepFingerprint(int64_t sweep_id) const;
  // Lease's refusal for a worker of `build` on sweep `sweep` (runner::FenceRefusal;
  // `who` names it); "" when the sweep is unknown, unbound or of that fingerprint.
  std::string Fence(const std::string& sweep, const ProcessProvenance* build,
                    const std::string& who) const;
  // Undoes a Lease whose persistence failed: the runs go back to the queue front.
  void UndoLease(const std::vector<LeaseGrant>& grants);

  // OK if (run_id, epoch) is worker_id's current, unexpired lease; otherwise
  // FAILED_PRECONDITION saying why (NOT_FOUND for an unknown run).
  absl::Status CheckLease(const std::string& worker_id, int64_t run_id, int64_t epoch) const;

  // The name table of a current lease (checked as by CheckLease), made on
  // first use: decode the lease's metrics into it, and only after this call
  // succeeded, so that nothing of a message for someone else's run is decoded
  // or interned. It lives until the lease ends (a later lease of the run gets
  // a fresh one); the caller's reference keeps it alive for the trials it
  // decodes.
  absl::StatusOr<std::shared_ptr<NameTable>> LeaseNames(const std::string& worker_id,
                                                        int64_t run_id, int64_t epoch);

  // Buffers streamed trials of a lease. Trials must continue the buffer
  // (first_trial == buffered + 1), or restart it (first_trial == 1, a resent
  // stream: the buffer, its snapshots and its byte count start over), not
  // exceed the run's trial count, and pass the run's MetricsRules, and no
  // snapshot may repeat one already buffered: INVALID_ARGUMENT otherwise,
  // naming the run, trial and field. RESOURCE_EXHAUSTED when they would take
  // the run past max_run_bytes or the worker past max_worker_bytes. On any
  // refusal nothing is buffered.
  absl::Status AppendMetrics(const std::string& worker_id, int64_t run_id, int64_t epoch,
                             std::vector<TrialMetrics> trials,
                             std::vector<ModuleSnapshot> snapshots);

  // One entry of a streamed message, for AppendBatch.
  struct MetricsAppend {
    int64_t run_id = 0;
    int64_t epoch = 0;
    std::vector<TrialMetrics> trials;
    std::vector<ModuleSnapshot> snapshots;
    absl::Status lease;  // out: CheckLease's verdict; the entry is skipped unless OK
    // A run recorded as epochs: its epochs, with its one trial (its last).
    std::vector<TrialEpoch> epochs = {};
  };
  // AppendMetrics for the entries of one message together (several may be
  // of one run, in order): an entry whose lease is not current is skipped
  // (its `lease` says why); if any other entry is refused (INVALID_ARGUMENT,
  // RESOURCE_EXHAUSTED, as AppendMetrics), that is returned and nothing of
  // the message is buffered.
  absl::Status AppendBatch(const std::string& worker_id, std::vector<MetricsAppend>& entries);

  // The cheap check before decoding: RESOURCE_EXHAUSTED if buffering
  // `bytes[i]` (BufferedBytes of the wire message) for runs[i], a restart if
  // restarts[i], in order, would exceed a budget. The runs' leases must have
  // been checked (LeaseNames); AppendBatch checks again.
  struct Room {
    int64_t run_id = 0;
    int64_t bytes = 0;
    bool restarts = false;  // first_trial == 1 (or epochs): the run's buffer starts over
  };
  absl::Status CheckRoom(const std::string& worker_id, const std::vector<Room>& entries) const;

  // What a lease buffers now, and all leases of a worker (BufferedBytes).
  int64_t BufferedBytesOf(int64_t run_id) const;
  int64_t WorkerBufferedBytes(const std::string& worker_id) const;

  // Takes the buffered results of a complete lease for committing; the run
  // is 'committing' (it cannot expire) until FinishCommit. The result's metric
  // names point into the lease's name table: *names (if given) receives it, to
  // be held as long as the result; the scheduler drops its own at FinishCommit.
  absl::StatusOr<RunResult> BeginCommit(const std::string& worker_id, int64_t run_id, int64_t epoch,
                                        std::shared_ptr<const NameTable>* names = nullptr);
  // The commit of a committing run ended with `status`, classified by
  // store::ClassifyWriteFailure: OK: done (and the degraded state, if any,
  // ends). The run's data (kData): attempts+1 (as an expiry), pending again,
  // failed for good at max_attempts with the cause. The store cannot write
  // (kStore): the degraded state begins (if not yet), and the run is parked
  // with `result` and `names` (kept alive for the probe) or, without a
  // result, pending again; no attempt counted. Not attempted (kNotRun):
  // pending again, no attempt counted.
  CommitVerdict FinishCommit(int64_t run_id, const absl::Status& status,
                             std::shared_ptr<const RunResult> result = nullptr,
                             std::shared_ptr<const NameTable> names = nullptr);

  // A worker reports that the run failed (the run returned an error).
  absl::Status BeginFail(const std::string& worker_id, int64_t run_id, int64_t epoch);
  // Recording the failure ended with `status`: OK: failed with `reason`;
  // otherwise as FinishCommit without a result (nothing is parked).
  CommitVerdict FinishFail(int64_t run_id, const absl::Status& status, const std::string& reason);

  // ---- The degraded state ----
  const std::optional<DegradedState>& degraded() const { return degraded_; }
  // Begins the degraded state with `cause`; false if it already was (the first
  // cause and time are kept).
  bool EnterDegraded(const std::string& cause);
  // Ends it (a write succeeded); returns how long it lasted (ms), or nullopt
  // if it was not degraded.
  std::optional<int64_t> LeaveDegraded();
  // What to write now, if anything: while degraded, once per
  // degraded_probe_ms, the parked commits (each to be committed and passed to
  // FinishCommit again; an empty vector: probe with a small write, and
  // LeaveDegraded if it succeeds); once no longer degraded, the parked
  // commits still left. nullopt: nothing is due.
  std::optional<std::vector<ParkedCommit>> TakeProbe();
  // Commits parked now (runs 'running' in Progress).
  size_t parked() const { return parked_.size(); }

  // Renews the worker's listed leases; returns the listed runs that it no
  // longer holds.
  std::vector<int64_t> Heartbeat(const std::string& worker_id,
                                 const std::vector<std::pair<int64_t, int64_t>>& held);

  // Re-queues (or fails, at max_attempts) every lease that has expired.
  std::vector<Expiry> ExpireLeases();

  // Cancels the pending and leased runs of a sweep; returns how many.
  int64_t Cancel(int64_t sweep_id);

  // Queues again the runs a resume or retry re-queued in the store
  // (ResultsStore::RequeueRuns, which the caller persists first): each of
  // `rows` held as failed or cancelled becomes pending at the back of the
  // queue, attempts and error starting over, with specs[i] as its
  // configuration; a run in any other phase (a cancelled run whose commit was
  // under way, now done) is left alone. Returns how many were queued.
  int64_t Requeue(const std::vector<store::RunRow>& rows, std::vector<v1::RunSpec> specs);

  std::vector<SweepProgress> Progress() const;
  std::optional<SweepProgress> Progress(int64_t sweep_id) const;
  // The sweeps that hold run `run_id` (empty for an unknown run).
  std::vector<int64_t> SweepsOf(int64_t run_id) const;
  // True when no run of any sweep is pending, leased or committing.
  bool Idle() const;

  std::optional<RunPhase> PhaseOf(int64_t run_id) const;
  int64_t EpochOf(int64_t run_id) const;

 private:
  struct RunState {
    // Every sweep that holds it; the first planned it first, and its fence applies.
    std::vector<int64_t> sweeps;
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
    std::vector<TrialEpoch> epochs;    // a run recorded as epochs: with its one buffered trial
    std::shared_ptr<NameTable> names;  // the lease's, made by LeaseNames; what `buffer` points into
    int64_t bytes = 0;                 // BufferedBytes of buffer and snapshots (until Release)
    std::set<std::tuple<int, int, std::string>> snapshot_keys;  // (trial, module, kind) buffered
    std::shared_ptr<const runner::MetricsRules> rules;          // made on the first append
  };
  struct SweepState {
    std::string name;
    std::vector<int64_t> run_ids;
    std::string fingerprint;  // the version fence (Lease); "" unbound
    std::string bound_build;  // the binding build, as BuildText says it
  };
  struct WorkerState {
    std::string name;
    int64_t last_seen_ms = 0;
    int threads = 1;    // as registered
    int held = 0;       // runs leased or committing with this worker_id
    int64_t bytes = 0;  // the sum of its leases' RunState::bytes
    std::shared_ptr<const ProcessProvenance> build;  // as registered; null: unknown
  };

  void Touch(const std::string& worker_id);
  // FinishCommit / FinishFail for a failed write of a committing run.
  // A verdict naming the run (id, key, epoch); the caller fills in the rest.
  static CommitVerdict VerdictFor(int64_t run_id, const RunState& r);
  CommitVerdict WriteFailed(int64_t run_id, RunState& r, const absl::Status& status,
                            std::shared_ptr<const RunResult> result,
                            std::shared_ptr<const NameTable> names);
  int CapOf(const WorkerState& w) const;
  // Ends the lease of a leased or committing run: its worker holds one lease
  // fewer, and its buffer and name table are dropped.
  void Release(RunState& r);
  // RESOURCE_EXHAUSTED if a run would buffer run_bytes and its worker
  // worker_bytes.
  absl::Status CheckBudgets(int64_t run_id, int64_t run_bytes, int64_t worker_bytes) const;

  const Clock* clock_;
  SchedulerOptions options_;
  std::string incarnation_;  // distinguishes worker ids across coordinator restarts
  int64_t next_worker_ = 1;
  std::unordered_map<int64_t, RunState> runs_;
  std::map<int64_t, SweepState> sweeps_;
  std::map<std::string, int64_t> sweep_by_name_;
  std::unordered_map<std::string, WorkerState> workers_;
  std::deque<int64_t> queue_;  // pending run ids (stale entries skipped on pop)
  // MetricsRules per configuration (the spec without its seed): building them
  // builds the Run (11-255 us, under the caller's lock), once per
  // configuration instead of once per lease. At most kMaxCachedRules entries.
  static constexpr size_t kMaxCachedRules = 1024;
  absl::StatusOr<std::shared_ptr<const runner::MetricsRules>> RulesOf(const v1::RunSpec& spec);
  std::unordered_map<std::string, std::shared_ptr<const runner::MetricsRules>> rules_cache_;

  // Failed writes: the degraded state and the commits parked for its probe.
  std::optional<DegradedState> degraded_;
  int64_t next_probe_ms_ = 0;
  std::map<int64_t, ParkedCommit> parked_;  // by run id; their runs are 'committing'
};

}  // namespace mmrl::farm
