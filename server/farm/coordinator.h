// The farm's coordinator: owns the results database (through one StoreWriter
// thread) and the Scheduler, and serves the client and worker gRPC services
// of proto/mmrl/v1/farm.proto as thin adapters over them.
//
//   gRPC handler threads --(mutex)--> Scheduler (leases, fencing, buffers)
//                        --Submit/wait--> StoreWriter --one transaction per batch--> SQLite
//   ticker thread: every tick_ms, expired leases are re-queued or failed;
//                  while degraded, the store is probed (Scheduler::TakeProbe);
//                  a sweep with claims whose runs have all ended has them
//                  decided, and an adaptive one may be planned a batch of
//                  seeds more (claims/adaptive.h; GetStatus shows the claims)
//
// Failed writes surface: a commit that fails on the run's own data counts as
// an attempt and is logged (stderr, one line, at most kLogBurst lines per
// 10 s); a store that cannot write puts the coordinator in the degraded state
// (logged once when it begins and once when it ends, shown by GetStatus; no
// leases meanwhile).
//
// Restart safety: Open() re-queues every run left 'running' by a previous
// coordinator and reloads every sweep; epochs are persisted before a lease is
// handed out, so a lease from before the restart can never write.
//
// Thread safety: every public method may be called from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/farm.pb.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/json_depth.h"
#include "runner/sweep.h"
#include "server/farm/admission.h"
#include "server/farm/clock.h"
#include "server/farm/scheduler.h"
#include "server/farm/store_writer.h"
#include "server/store/sweep_plan.h"

namespace grpc {
class Server;
class Channel;
class Service;
}  // namespace grpc

namespace mmrl::farm {

// Defaults of the submission limits (mmrl-coordinator's flags; README,
// "Submission limits"). Every sweep file in sweeps/ and sweeps/search/
// together is 2 501 runs: ten times that may be queued (a queued run costs
// ~3.5 KB). Submissions are rare (one per sweep; reproduce.sh runs the sweeps
// in turn) and one at the 10 000-run limit raises the peak by ~35 MB: two at once.
inline constexpr size_t kDefaultMaxQueuedRuns = 25000;
inline constexpr int kDefaultMaxConcurrentSubmits = 2;
// The flags' largest values.
inline constexpr size_t kMaxQueuedRunsCap = 10000000;
inline constexpr int kMaxConcurrentSubmitsCap = 64;

struct CoordinatorOptions {
  std::string db_path;                 // results database (created if missing); required
  std::string listen = "127.0.0.1:0";  // HOST:PORT; port 0 picks a free port; "": in-process only
  std::string token;                   // shared token; empty: none (loopback only)
  std::string tls_cert_file;           // PEM server certificate; empty: plaintext
  std::string tls_key_file;            // PEM private key of tls_cert_file
  SchedulerOptions scheduler;          // lease time, retry limit, leases per worker
  int64_t tick_ms = 100;               // how often expired leases are collected (ms)
  int64_t idle_retry_ms = 50;          // a worker with nothing to lease asks again after (ms)
  int max_message_bytes = 64 << 20;    // largest request accepted (bytes)
  // What submissions may make the coordinator hold; over a limit SubmitSweep
  // is refused (INVALID_ARGUMENT for a sweep too large by itself, else
  // RESOURCE_EXHAUSTED) before anything is written.
  size_t max_runs_per_sweep = runner::kDefaultMaxRunsPerSweep;  // runs one sweep may expand to
  size_t max_queued_runs = kDefaultMaxQueuedRuns;  // pending + leased runs, over all sweeps
  int max_concurrent_submits = kDefaultMaxConcurrentSubmits;  // SubmitSweeps expanding at once
  int max_json_depth = runner::kMaxJsonDepth;  // nesting of a submitted sweep (runner/json_depth.h)
  // The results database's size limit (bytes; SQLite's max_page_count): past
  // it a commit fails as on a full disk and the coordinator is degraded until
  // the limit is raised (SetMaxDbBytes) or room is made. 0: none (the disk's
  // free space is the limit). mmrl-coordinator --max-db-bytes.
  int64_t max_db_bytes = 0;
  // Whether the claims of the sweeps the store holds are decided when it is
  // opened (so that GetStatus shows them) or only once their runs change or
  // they are submitted again. Off for `mmrl local`, which waits for its own
  // sweep only: deciding every other sweep of the file again took ~0.3 CPU-s
  // per invocation once the paper's sweeps were stored.
  bool decide_loaded_claims = true;
};

class Coordinator {
 public:
  // Opens the store, re-queues interrupted runs and loads every sweep. Does
  // not listen; see Start().
  static absl::StatusOr<std::unique_ptr<Coordinator>> Open(CoordinatorOptions options,
                                                           const Clock* clock);
  ~Coordinator();  // Shutdown()s
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  // Listens on options.listen (refused: a non-loopback address without a
  // token) and starts the ticker. Returns the bound port (0 when listen is
  // empty: in-process channels only).
  absl::StatusOr<int> Start();
  // An in-process channel to the running server (for `mmrl local` and tests).
  std::shared_ptr<grpc::Channel> InProcessChannel();
  // Stops serving (open calls get up to 2 s), then drains the writer.
  void Shutdown();

  // Collects expired leases now (the ticker calls this every tick_ms).
  void Tick();
  // True when no run is pending, leased or being committed, and no sweep's
  // claims await a decision (which may add runs: adaptive seeds).
  bool Idle();
  // The version fence's refusal of a build for sweep `sweep` (Scheduler::Fence);
  // "" when it may run it. `mmrl local` asks before it starts its workers.
  std::string Fence(const std::string& sweep, const ProcessProvenance* build,
                    const std::string& who);
  Scheduler& scheduler_for_test() { return scheduler_; }
  // The admission SubmitSweep passes: a test holds its slots to see a call refused.
  Admission& submit_admission_for_test() { return submit_admission_; }
  // Changes the database's size limit (CoordinatorOptions::max_db_bytes) now.
  absl::Status SetMaxDbBytes(int64_t max_bytes);
  int64_t transactions() const { return writer_->transactions(); }
  // CPU time of the store's writer thread and of its WAL checkpointer's, s
  // (final after Shutdown()): `mmrl local`'s cpu: line.
  double writer_cpu_seconds() const { return writer_->cpu_seconds(); }
  double checkpoint_cpu_seconds() const { return writer_->checkpoint_cpu_seconds(); }

 private:
  class ClientService;
  class WorkerService;

  Coordinator(CoordinatorOptions options, const Clock* clock, std::unique_ptr<StoreWriter> writer);
  absl::Status Load();

  // Records `plan` in the store (store::RecordPlan, on the writer) and hands
  // the scheduler the runs it lacks; *created when the sweep is new to the
  // scheduler. The caller holds submit_mu_ (not mu_).
  absl::StatusOr<store::RecordedPlan> RecordAndQueue(const store::SweepPlan& plan, bool* created);

  // ---- Claims and adaptive seeds (claims/adaptive.h) ----
  // A sweep with claims, as the coordinator last decided them.
  struct SweepClaimsState {
    v1::Sweep spec;  // as stored (planned seeds included)
    // Its done runs when its claims were last decided: a decision is due again
    // once more are done (a batch, a retry, a resume) or its spec changed.
    int64_t decided_done = -1;
    std::vector<v1::ClaimState> claims;
    // Loaded with decide_loaded_claims off and not decided since.
    bool deferred = false;
  };
  // Tracks sweep `sweep_id` if its stored spec states claims (`loaded`: read
  // from the store at Open, else submitted). Caller holds mu_.
  void TrackClaims(int64_t sweep_id, const std::string& spec_json, bool loaded = false);
  // True when every run of a tracked sweep has ended (none pending, leased or
  // committing) and its claims were not decided at this many done runs. Caller
  // holds mu_.
  bool AwaitsDecision(int64_t sweep_id) const;
  // Decides the claims of the sweeps that await it, and plans the next batch
  // of an adaptive sweep whose claims are undecided (the ticker calls this).
  void DecideClaims();
  // Wakes the ticker now when one of `sweep_ids` (those of runs just settled,
  // or a sweep just submitted) awaits a decision, so that deciding does not
  // wait for the tick; only those sweeps are looked at. Without mu_.
  void WakeIfDecisionDue(const std::set<int64_t>& sweep_ids);

  // ---- Failed writes (called without mu_) ----
  // Persists and logs what FinishCommit / FinishFail decided.
  void Settle(const std::vector<CommitVerdict>& verdicts);
  // A write of `what` that is not a run's commit failed: a store that cannot
  // write begins the degraded state (logged).
  void NoteWriteFailure(const absl::Status& status, const std::string& what);
  // Logs the degraded state's beginning (cause from the scheduler) or end.
  void LogDegraded(bool entered, std::optional<int64_t> lasted_ms, const std::string& how);
  // Retries the parked commits, or probes with a small write, when due.
  void Probe();
  // One stderr line, unless kLogBurst lines were printed in the last 10 s
  // (then it is counted, and the count printed with the next line let through).
  void LogLimited(const std::string& line);

  CoordinatorOptions options_;
  std::unique_ptr<StoreWriter> writer_;
  std::mutex mu_;  // guards scheduler_ and claims_
  Scheduler scheduler_;
  std::map<int64_t, SweepClaimsState> claims_;  // by sweep id
  // What DecideClaims keeps between its decisions (the reader and, per sweep,
  // a claims::DecisionCache), guarded by decide_mu_ (held over a whole
  // DecideClaims: the ticker's and a test's Tick()).
  struct Decisions;
  std::mutex decide_mu_;
  std::unique_ptr<Decisions> decisions_;
  std::mutex submit_mu_;        // one SubmitSweep records and adds its sweep at a time
  Admission submit_admission_;  // SubmitSweeps past the token check (max_concurrent_submits)
  std::unique_ptr<ClientService> client_service_;
  std::unique_ptr<WorkerService> worker_service_;
  std::unique_ptr<grpc::Server> server_;
  std::atomic<bool> stopping_{false};
  std::thread ticker_;
  std::mutex ticker_mu_;
  std::condition_variable ticker_cv_;
  bool decision_due_ = false;  // guarded by ticker_mu_: WakeIfDecisionDue asked for a Tick
  std::mutex shutdown_mu_;
  bool shut_down_ = false;
  const int64_t started_ms_;
  const Clock* clock_;

  // Rate limit of LogLimited: 10 lines per 10 s shows every failing run of a
  // sweep whose few runs fail (3 lines each at --max-attempts 3), while a
  // sweep whose every commit fails (a trigger, a broken schema) cannot flood
  // the log; the suppressed lines are counted.
  static constexpr int kLogBurst = 10;
  std::mutex log_mu_;
  int64_t log_window_ms_ = 0;  // start of the current 10 s window
  int log_lines_ = 0;          // lines printed in it
  int64_t log_suppressed_ = 0;
};

}  // namespace mmrl::farm
