// The farm worker's internals (worker/farm_worker.h is the interface): the
// Worker class behind RunFarmWorker, shared by farm_worker.cc (register,
// lease and start runs, heartbeat, the main loop) and farm_worker_report.cc
// (stream a group of finished runs' metrics, then complete or fail them).
//
// Thread safety: as documented on the members; `mu_` guards the lease state
// shared with the heartbeat thread.
#pragma once

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run_result.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "server/farm/auth.h"
#include "worker/bounded_queue.h"
#include "worker/farm_worker.h"
#include "worker/run_pool.h"

namespace mmrl::worker::internal {

using SteadyTime = std::chrono::steady_clock::time_point;

struct Outcome {
  int64_t run_id = 0;
  int64_t epoch = 0;
  absl::StatusOr<RunResult> result;
  double cpu_s = 0;  // the pool thread's CPU time in runner::ExecuteRun
};

inline absl::Status FromGrpc(const grpc::Status& s) {
  if (s.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

inline bool Transient(const absl::Status& s) {
  return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s) || absl::IsAborted(s) ||
         absl::IsCancelled(s) || absl::IsInternal(s) || absl::IsUnknown(s);
}

class Backoff {
 public:
  // `channel` (may be null) is watched while sleeping: see Sleep().
  Backoff(int64_t max_ms, const std::atomic<bool>* stop, std::shared_ptr<grpc::Channel> channel)
      : max_ms_(max_ms), stop_(stop), channel_(std::move(channel)), rng_(std::random_device{}()) {}
  void Reset() { ms_ = 0; }
  // The cap, with +-25% jitter (ms): how long to hold back after a refusal.
  int64_t JitteredCapMs() {
    std::uniform_int_distribution<int64_t> jitter(-max_ms_ / 4, max_ms_ / 4);
    return std::max<int64_t>(10, max_ms_ + jitter(rng_));
  }
  // Sleeps 25 ms, then doubling up to the cap, with +-25% jitter; returns
  // within 10 ms of *stop becoming true (after >= 10 ms, so that retries never
  // spin). If the channel is not connected when the sleep begins, the sleep
  // also ends as soon as it connects (the coordinator is back): the wait
  // polls the channel, so a reconnection is seen at once rather than by
  // gRPC's 5 s backup poller. Reconnection attempts are gRPC's own, paced by
  // the channel's reconnect backoff (server/farm/channel.cc).
  void Sleep() {
    ms_ = ms_ == 0 ? 25 : std::min(max_ms_, 2 * ms_);
    std::uniform_int_distribution<int64_t> jitter(-ms_ / 4, ms_ / 4);
    const auto until =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(ms_ + jitter(rng_));
    const bool watch = channel_ != nullptr && channel_->GetState(false) != GRPC_CHANNEL_READY;
    for (;;) {
      const auto now = std::chrono::steady_clock::now();
      if (now >= until) return;
      const auto slice =
          std::min<std::chrono::steady_clock::duration>(until - now, std::chrono::milliseconds(10));
      if (watch) {
        const grpc_connectivity_state state = channel_->GetState(/*try_to_connect=*/true);
        if (state == GRPC_CHANNEL_READY) return;
        (void)channel_->WaitForStateChange(state, std::chrono::system_clock::now() + slice);
      } else {
        std::this_thread::sleep_for(slice);
      }
      if (stop_ != nullptr && stop_->load()) return;
    }
  }

 private:
  int64_t max_ms_;
  const std::atomic<bool>* stop_;
  std::shared_ptr<grpc::Channel> channel_;
  int64_t ms_ = 0;
  std::mt19937_64 rng_;
};

class Worker {
 public:
  Worker(std::shared_ptr<grpc::Channel> channel, const FarmWorkerOptions& options)
      : stub_(v1::FarmWorker::NewStub(channel)),
        options_(options),
        cap_(options.max_leased > 0 ? options.max_leased : options.threads),
        outcomes_(std::make_shared<BoundedQueue<Outcome>>(static_cast<size_t>(cap_))),
        backoff_(options.max_backoff_ms, options.stop, channel) {}

  absl::Status Run(FarmWorkerStats* stats);

 private:
  bool Stopping() const { return options_.stop != nullptr && options_.stop->load(); }
  // True once stop_grace_ms has passed since a stop was first seen here.
  // Main thread only.
  bool PastGrace() {
    if (!Stopping() || options_.stop_grace_ms < 0) return false;
    const SteadyTime now = std::chrono::steady_clock::now();
    if (!stop_seen_) stop_seen_ = now;
    return now - *stop_seen_ >= std::chrono::milliseconds(options_.stop_grace_ms);
  }
  std::unique_ptr<grpc::ClientContext> Context() const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(
        std::chrono::system_clock::now() +
        std::chrono::milliseconds(Stopping() ? std::min<int64_t>(options_.rpc_timeout_ms, 5000)
                                             : options_.rpc_timeout_ms));
    farm::AttachToken(ctx.get(), options_.token);
    return ctx;
  }
  // Registers (retrying transient failures); a fatal answer is returned.
  absl::Status Register();
  // Leases up to n runs and starts them; returns the retry hint when none.
  absl::StatusOr<int64_t> LeaseAndStart(int n);
  // Reports finished runs; retries transient failures.
  void Report(std::vector<Outcome>& batch);
  absl::Status StreamAndComplete(std::vector<Outcome*>& ok, std::set<int64_t>* rejected,
                                 std::set<int64_t>* acked);
  void HeartbeatLoop();
  // Called on every failed RPC: true when the caller should retry.
  bool HandleFailure(const absl::Status& s);
  // A LeaseRuns or CompleteRun answer said whether the coordinator is
  // degraded (its store cannot write): logs the change (once each way) and,
  // while degraded, holds leasing back for `retry_after_ms`. Main thread only.
  void NoteDegraded(const v1::Degraded* degraded, int64_t retry_after_ms);

  std::unique_ptr<v1::FarmWorker::Stub> stub_;
  const FarmWorkerOptions options_;
  const int cap_;
  std::unique_ptr<RunPool> pool_;  // runs the leased runs, `threads` at a time
  // Shared with the pool's jobs, which may outlive the Worker (stop_grace_ms).
  std::shared_ptr<BoundedQueue<Outcome>> outcomes_;
  Backoff backoff_;
  SteadyTime last_contact_ = std::chrono::steady_clock::now();
  std::optional<SteadyTime> stop_seen_;
  absl::Status gave_up_;  // the last failure once give_up_after_ms passed; main thread only
  // Main thread only: the coordinator said it is degraded, or refused a lease
  // with RESOURCE_EXHAUSTED; no LeaseRuns before lease_not_before_.
  bool degraded_ = false;
  bool refused_ = false;  // the last LeaseRuns got RESOURCE_EXHAUSTED
  SteadyTime lease_not_before_ = std::chrono::steady_clock::now();
  FarmWorkerStats stats_;

  std::mutex mu_;  // guards the fields below
  std::condition_variable cv_;
  std::string worker_id_;
  int64_t heartbeat_ms_ = 1000;
  std::map<int64_t, int64_t> held_;  // run id -> epoch, for every run not yet reported
  std::set<int64_t> lost_;           // held runs whose lease the coordinator took back
  bool need_register_ = false;
  bool finished_ = false;  // tells the heartbeat thread to exit
};

}  // namespace mmrl::worker::internal
