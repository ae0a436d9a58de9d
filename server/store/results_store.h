// The SQLite results store: the one place where runs, trials and module
// snapshots are written. The coordinator owns it; `mmrl run` and the
// in-process sweep runner use it the same way.
//
// Thread safety: a ResultsStore is one SQLite connection and must be used from
// one thread at a time (the writer thread). Readers in other processes
// (`sqlite3`, `mmrl query`, the report) never block it and are never blocked:
// the database runs in WAL mode.
//
// Durability: every public write is one transaction. A run's results (its
// trials, module rows and snapshots, and its status becoming 'done') commit
// together or not at all, so a crash never leaves a half-written run.
//
// Schema: the tables sweeps, runs (one row per planned run, with its status),
// trials, module_trials, snapshots and, from version 3, trial_metrics,
// module_metrics and traces, from version 4 provenance (one row per
// committed run: build, fingerprint, process, attempt, timing), and from
// version 5 retries (a run's earlier round, one row per resume or retry), from
// version 7 runs.identity and sweep_runs (a run is stored once per
// configuration and seed, and linked from every sweep that planned it); each declared once, with
// its columns, in tables.h (kSchemaVersion, in PRAGMA user_version), and documented in README.md.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run_result.h"
#include "server/store/tables.h"

namespace mmrl::store {

class WalCheckpointer;

// A run as planned, before it has results.
struct PlannedRun {
  std::string run_key;      // unique within its sweep; canonical (see runner/sweep.h)
  std::string experiment;   // "hunting"
  std::string agent;        // "flat-q", "cql", "mmrl"
  uint64_t seed = 0;        // < 2^63 (SQLite INTEGER)
  int trials = 0;           // requested trials, >= 1
  std::string config_json;  // the resolved RunSpec as JSON
};

// A run as stored.
struct RunRow {
  int64_t run_id = 0;
  std::optional<int64_t> sweep_id;  // empty for a standalone `mmrl run`
  PlannedRun plan;
  std::string status;       // pending|running|done|failed|cancelled
  std::string error;        // set when status is failed
  int64_t lease_epoch = 0;  // the farm's fencing epoch of the latest lease (0: never leased)
  int attempts = 0;         // leases of this run that expired
};

// A sweep as stored.
struct SweepRow {
  int64_t sweep_id = 0;
  std::string name;
  std::string spec_json;
};

// The farm leased run `run_id` under fencing epoch `epoch`.
struct LeaseRecord {
  int64_t run_id = 0;
  int64_t epoch = 0;
};

class ResultsStore {
 public:
  // Opens (creating if missing) a database for writing, enables WAL, and
  // creates or migrates the schema. Refuses a database whose
  // user_version is newer than kSchemaVersion, or a file that is not SQLite.
  static absl::StatusOr<std::unique_ptr<ResultsStore>> Open(const std::string& path);

  ~ResultsStore();
  ResultsStore(const ResultsStore&) = delete;
  ResultsStore& operator=(const ResultsStore&) = delete;

  // Registers a sweep and its planned runs in one transaction, and returns
  // the sweep id. A planned run whose configuration and seed is stored
  // already (runs.identity: planned by another sweep, or `mmrl run`) is
  // linked, as it is (done runs are not run again); any other is inserted as
  // 'pending'. Either way sweep_runs names it under the sweep's run key. If a sweep of this name
  // exists with the same spec, nothing is written and its id is returned (resume). If it exists
  // with a different spec: FAILED_PRECONDITION naming the sweep.
  absl::StatusOr<int64_t> EnsureSweep(const std::string& name, const std::string& spec_json,
                                      std::span<const PlannedRun> runs);

  // The id and stored spec of the sweep named `name`; nullopt if there is none.
  absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> FindSweep(const std::string& name);
  // Grows sweep `sweep_id` (issue 11: runner/sweep_growth.h decides that it
  // may): its spec becomes `spec_json` and `runs` are added as pending, in one
  // transaction. FAILED_PRECONDITION, nothing written, if its stored spec is
  // no longer `stored_spec` (another submission grew it first);
  // INVALID_ARGUMENT for a bad plan.
  absl::Status GrowSweep(int64_t sweep_id, const std::string& stored_spec,
                         const std::string& spec_json, std::span<const PlannedRun> runs);

  // The runs of a sweep, in run_id order; `status` filters when non-empty.
  absl::StatusOr<std::vector<RunRow>> ListRuns(int64_t sweep_id, const std::string& status = "");

  // The stored run of this resolved configuration (seed included), by its
  // identity (runs.identity): its run id and status; nullopt if none.
  absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> FindRun(
      const std::string& config_json);

  // Inserts a standalone run (no sweep) together with its results, status
  // 'done', in one transaction; returns its run id. ALREADY_EXISTS, nothing
  // written, if a run of this configuration and seed is stored (FindRun).
  absl::StatusOr<int64_t> InsertCompletedRun(const PlannedRun& plan, const RunResult& result);

  // Commits the results of existing runs (result.run_id) and marks them 'done',
  // all in one transaction. A run that is already 'done' is refused with
  // FAILED_PRECONDITION and nothing of the batch is written.
  absl::Status CommitRuns(std::span<const RunResult> results);

  // Marks a run 'failed' with a reason.
  absl::Status FailRun(int64_t run_id, const std::string& error);

  // ---- For the farm's coordinator (the one writer) ----

  // Every sweep, in sweep_id order.
  absl::StatusOr<std::vector<SweepRow>> ListSweeps();

  // Marks leased runs 'running' with their new epoch, in one transaction. A
  // run that is not pending or running is refused (FAILED_PRECONDITION) and
  // nothing is written.
  absl::Status RecordLeases(std::span<const LeaseRecord> leases);

  // Puts a run whose lease expired back to 'pending' with its attempt count.
  // A run that is done, failed or cancelled is left alone.
  absl::Status RequeueRun(int64_t run_id, int attempts);

  // At coordinator start: every 'running' run (its lease died with the last
  // coordinator) goes back to 'pending'. Returns how many.
  absl::StatusOr<int64_t> RequeueInterrupted();

  // The build that executed a sweep's first run (the earliest started_at
  // among its runs' provenance rows with a fingerprint): what the sweep's
  // numerics are bound to (the farm's version fence, `run-sweep`'s check).
  // Only its version, commit, dirty flag, diff hash and fingerprint are set;
  // empty when no run of the sweep has a fingerprint.
  absl::StatusOr<std::optional<ProcessProvenance>> SweepBinding(int64_t sweep_id);

  // Marks the pending and running runs of a sweep 'cancelled'; returns how many.
  absl::StatusOr<int64_t> CancelRuns(int64_t sweep_id);

  // Puts runs of sweep `name` back in the queue (issue 11, "resume and
  // retry"), in one transaction: kResume takes its cancelled runs, kRetry
  // its failed ones and, unless `failed_only`, its cancelled ones too. Each
  // becomes 'pending' with attempts 0, error and finished_at NULL, and gets a
  // `retries` row keeping what it had (status, attempts, error, finish time);
  // done runs are never touched. Returns those runs as they are now, in
  // run_id order. NOT_FOUND if there is no such sweep; FAILED_PRECONDITION,
  // nothing written, if it has no run to take ("sweep 'S' is not cancelled"
  // for a resume).
  enum class Requeue { kResume, kRetry };
  absl::StatusOr<std::vector<RunRow>> RequeueRuns(const std::string& name, Requeue which,
                                                  bool failed_only = false);

  // Runs several writes in one transaction, each in a savepoint of its own:
  // (*results)[i] is ops[i]'s status, and a failed op leaves no trace while
  // the others still commit. Returns the commit's status; when it fails,
  // nothing of the batch is written (whatever *results says).
  using Op = std::function<absl::Status(ResultsStore&)>;
  absl::Status RunBatch(std::span<const Op> ops, std::vector<absl::Status>* results);

  // Bounds the database file to about `max_bytes` (SQLite's max_page_count,
  // for this connection; never below the pages already used): a write that
  // needs more fails with SQLITE_FULL, as on a full disk. 0: no limit but
  // SQLite's own. Raising it again is "space returns".
  absl::Status LimitSize(int64_t max_bytes);

  // The smallest real write: rewrites PRAGMA user_version with its value, in
  // a transaction of its own (a savepoint inside RunBatch). It shows that the
  // store can write (not read-only, no I/O error, not locked), not that it
  // has room for new pages: the farm probes with it only when it has no
  // failed commit to retry.
  absl::Status ProbeWrite();

  // Hands this connection's WAL checkpoints to `checkpointer` (which must
  // outlive the store): after a commit that leaves kRequestPages in the WAL
  // it is asked for one; at kInlinePages the store checkpoints inline.
  // Without this, SQLite checkpoints on the writer's thread (the default).
  void DelegateCheckpoints(WalCheckpointer* checkpointer);

 private:
  struct Impl;
  explicit ResultsStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmrl::store
