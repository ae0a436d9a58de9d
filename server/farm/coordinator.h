// The farm's coordinator: owns the results database (through one StoreWriter
// thread) and the Scheduler, and serves the client and worker gRPC services
// of proto/mmrl/v1/farm.proto as thin adapters over them.
//
//   gRPC handler threads --(mutex)--> Scheduler (leases, fencing, buffers)
//                        --Submit/wait--> StoreWriter --one transaction per batch--> SQLite
//   ticker thread: every tick_ms, expired leases are re-queued or failed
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
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "runner/sweep.h"
#include "server/farm/admission.h"
#include "server/farm/clock.h"
#include "server/farm/scheduler.h"
#include "server/farm/store_writer.h"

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
  // True when no run is pending, leased or being committed.
  bool Idle();
  Scheduler& scheduler_for_test() { return scheduler_; }
  // The admission SubmitSweep passes: a test holds its slots to see a call refused.
  Admission& submit_admission_for_test() { return submit_admission_; }
  int64_t transactions() const { return writer_->transactions(); }

 private:
  class ClientService;
  class WorkerService;

  Coordinator(CoordinatorOptions options, const Clock* clock, std::unique_ptr<StoreWriter> writer);
  absl::Status Load();

  CoordinatorOptions options_;
  std::unique_ptr<StoreWriter> writer_;
  std::mutex mu_;  // guards scheduler_
  Scheduler scheduler_;
  std::mutex submit_mu_;        // one SubmitSweep records and adds its sweep at a time
  Admission submit_admission_;  // SubmitSweeps past the token check (max_concurrent_submits)
  std::unique_ptr<ClientService> client_service_;
  std::unique_ptr<WorkerService> worker_service_;
  std::unique_ptr<grpc::Server> server_;
  std::atomic<bool> stopping_{false};
  std::thread ticker_;
  std::mutex ticker_mu_;
  std::condition_variable ticker_cv_;
  std::mutex shutdown_mu_;
  bool shut_down_ = false;
  const int64_t started_ms_;
  const Clock* clock_;
};

}  // namespace mmrl::farm
