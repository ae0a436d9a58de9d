// RunFarmWorker and the Worker main loop: register, lease and start runs on
// the run pool, heartbeat; reporting is in farm_worker_report.cc.
#include "worker/farm_worker.h"

#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "base/cpu_time.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/execute.h"
#include "runner/provenance.h"
#include "server/farm/auth.h"
#include "server/farm/codec.h"
#include "worker/bounded_queue.h"
#include "worker/farm_worker_impl.h"

namespace mmrl::worker {
namespace internal {

absl::Status Worker::Register() {
  for (;;) {
    if (Stopping()) return absl::CancelledError("stopped while registering");
    v1::RegisterRequest req;
    req.set_name(options_.name);
    req.set_threads(options_.threads);
    for (const std::string& f : farm::TrialScalarFields()) req.add_trial_scalar_fields(f);
    for (const std::string& f : farm::TrialModuleFields()) req.add_trial_module_fields(f);
    for (const std::string& f : farm::TrialEpochFields()) req.add_trial_epoch_fields(f);
    farm::EncodeBuild(*runner::ThisProcess(), req.mutable_build());
    v1::RegisterResponse resp;
    const absl::Status s = FromGrpc(stub_->Register(Context().get(), req, &resp));
    if (s.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      worker_id_ = resp.worker_id();
      heartbeat_ms_ = std::max<int64_t>(1, resp.heartbeat_ms());
      need_register_ = false;
      // Leases from before belong to a coordinator that forgot us.
      for (const auto& [run_id, epoch] : held_) lost_.insert(run_id);
      backoff_.Reset();
      last_contact_ = std::chrono::steady_clock::now();
      return absl::OkStatus();
    }
    if (!HandleFailure(s)) return s;
  }
}

bool Worker::HandleFailure(const absl::Status& s) {
  if (absl::IsNotFound(s)) {  // unknown worker: the coordinator restarted
    std::lock_guard<std::mutex> lock(mu_);
    need_register_ = true;
    return true;
  }
  if (!Transient(s)) return false;
  if (PastGrace()) return false;  // stopping: one try per call from now on
  if (options_.give_up_after_ms > 0 && std::chrono::steady_clock::now() - last_contact_ >
                                           std::chrono::milliseconds(options_.give_up_after_ms)) {
    gave_up_ = s;  // the worker ends (after its held runs) with this status
    return false;
  }
  backoff_.Sleep();
  return true;
}

absl::StatusOr<int64_t> Worker::LeaseAndStart(int n) {
  v1::LeaseRunsRequest req;
  {
    std::lock_guard<std::mutex> lock(mu_);
    req.set_worker_id(worker_id_);
  }
  req.set_max_runs(n);
  v1::LeaseRunsResponse resp;
  const absl::Status s = FromGrpc(stub_->LeaseRuns(Context().get(), req, &resp));
  if (!s.ok()) return s;
  backoff_.Reset();
  last_contact_ = std::chrono::steady_clock::now();
  refused_ = false;
  NoteDegraded(resp.has_degraded() ? &resp.degraded() : nullptr, resp.retry_after_ms());
  for (v1::Lease& lease : *resp.mutable_leases()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      held_[lease.run_id()] = lease.epoch();
    }
    auto spec = std::make_shared<v1::RunSpec>(std::move(*lease.mutable_spec()));
    const int64_t run_id = lease.run_id(), epoch = lease.epoch();
    pool_->Enqueue([outcomes = outcomes_, spec, run_id, epoch] {
      Outcome out;
      out.run_id = run_id;
      out.epoch = epoch;
      const double start = ThreadCpuSeconds();
      out.result = runner::ExecuteRun(*spec);
      out.cpu_s = ThreadCpuSeconds() - start;
      if (out.result.ok()) out.result->run_id = run_id;
      outcomes->Push(std::move(out));  // capacity == runs held: never blocks
    });
  }
  return resp.leases().empty() ? std::max<int64_t>(1, resp.retry_after_ms()) : 0;
}

void Worker::NoteDegraded(const v1::Degraded* degraded, int64_t retry_after_ms) {
  if (degraded == nullptr) {
    if (degraded_) std::cerr << "mmrl-worker: the coordinator can write again; leasing resumes\n";
    degraded_ = false;
    return;
  }
  if (!degraded_) {
    std::cerr << "mmrl-worker: the coordinator is degraded since "
              << absl::FormatTime("%Y-%m-%d %H:%M:%S UTC",
                                  absl::FromUnixMillis(degraded->since_unix_ms()),
                                  absl::UTCTimeZone())
              << " (its store cannot write: " << degraded->cause()
              << "); no runs are leased, asking again every "
              << std::max<int64_t>(retry_after_ms, 1) << " ms\n";
  }
  degraded_ = true;
  lease_not_before_ = std::chrono::steady_clock::now() +
                      std::chrono::milliseconds(std::max<int64_t>(retry_after_ms, 1));
}

void Worker::HeartbeatLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait_for(lock, std::chrono::milliseconds(heartbeat_ms_), [&] { return finished_; });
    if (finished_) return;
    v1::HeartbeatRequest req;
    req.set_worker_id(worker_id_);
    for (const auto& [run_id, epoch] : held_) {
      if (lost_.count(run_id) > 0) continue;
      v1::RunRef* ref = req.add_held();
      ref->set_run_id(run_id);
      ref->set_epoch(epoch);
    }
    lock.unlock();
    v1::HeartbeatResponse resp;
    const absl::Status s = FromGrpc(stub_->Heartbeat(Context().get(), req, &resp));
    lock.lock();
    if (s.ok()) {
      for (int64_t run_id : resp.lost_run_ids()) lost_.insert(run_id);
    } else if (absl::IsNotFound(s)) {
      need_register_ = true;
    }
  }
}

absl::Status Worker::Run(FarmWorkerStats* stats) {
  if (options_.threads < 1 || options_.threads > kMaxPoolThreads) {
    return absl::InvalidArgumentError(
        absl::StrCat("threads must be in [1, 256], got ", options_.threads));
  }
  if (absl::Status s = Register(); !s.ok()) return Stopping() ? absl::OkStatus() : s;
  pool_ = std::make_unique<RunPool>(options_.threads);
  std::thread heartbeat([this] { HeartbeatLoop(); });
  absl::Status status = absl::OkStatus();
  std::vector<Outcome> batch;
  for (;;) {
    size_t held = 0;
    bool reregister = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      held = held_.size();
      reregister = need_register_;
    }
    if (status.ok() && !gave_up_.ok()) status = gave_up_;
    if ((Stopping() || !status.ok()) && held == 0) break;
    if (PastGrace()) {  // report what finished (one try), leave the rest to lease expiry
      batch.clear();
      Outcome next;
      while (outcomes_->PopFor(std::chrono::milliseconds(0), &next))
        batch.push_back(std::move(next));
      if (!batch.empty()) Report(batch);
      std::lock_guard<std::mutex> lock(mu_);
      stats_.runs_abandoned = static_cast<int64_t>(held_.size());
      break;
    }
    if (reregister && !Stopping()) {
      if (absl::Status s = Register(); !s.ok()) {
        status = s;
        if (held == 0) break;
      }
    }
    // Short waits: a stop request is noticed within 20 ms.
    int64_t wait_ms = 20;
    if (!Stopping() && status.ok() && held < static_cast<size_t>(cap_) &&
        std::chrono::steady_clock::now() >= lease_not_before_) {
      absl::StatusOr<int64_t> retry = LeaseAndStart(cap_ - static_cast<int>(held));
      if (retry.ok()) {
        // Nothing to lease (retry > 0) while runs of ours are in flight: new
        // work comes with a new sweep or, for an adaptive one, once its runs
        // (ours among them) have ended, so wait for one of ours rather than
        // ask again after the coordinator's short retry (2 ms in `mmrl local`:
        // its polls were ~2% of a pendulum sweep's CPU). With none in flight,
        // ask again as told: a decision about to add runs is coming.
        wait_ms = std::min<int64_t>(*retry > 0 && held > 0 ? 20 : *retry, 20);
      } else if (absl::IsResourceExhausted(retry.status())) {
        // The coordinator answered, but cannot lease now (its store is full,
        // on a coordinator that predates the degraded answer): not a reason
        // to exit; ask again after a backoff, collecting finished runs meanwhile.
        last_contact_ = std::chrono::steady_clock::now();
        if (!refused_) {
          std::cerr << "mmrl-worker: LeaseRuns refused, asking again every ~"
                    << options_.max_backoff_ms << " ms: " << retry.status() << "\n";
        }
        refused_ = true;
        lease_not_before_ =
            std::chrono::steady_clock::now() + std::chrono::milliseconds(backoff_.JitteredCapMs());
      } else if (!HandleFailure(retry.status())) {
        status = retry.status();
        if (held == 0) break;
      } else {
        wait_ms = 0;
      }
    }
    // Collect what finished, then report it as one group.
    batch.clear();
    Outcome next;
    if (!outcomes_->PopFor(std::chrono::milliseconds(wait_ms), &next)) continue;
    batch.push_back(std::move(next));
    while (outcomes_->PopFor(std::chrono::milliseconds(0), &next)) batch.push_back(std::move(next));
    for (const Outcome& o : batch) stats_.compute_s += o.cpu_s;
    Report(batch);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    finished_ = true;
  }
  cv_.notify_all();
  heartbeat.join();
  if (stats_.runs_abandoned > 0) {
    (void)pool_.release();  // its jobs still run; they only touch `outcomes_`, which they share
  } else {
    pool_.reset();
  }
  if (stats != nullptr) *stats = stats_;
  return status;
}

}  // namespace internal

absl::Status RunFarmWorker(std::shared_ptr<grpc::Channel> channel, const FarmWorkerOptions& options,
                           FarmWorkerStats* stats) {
  FarmWorkerOptions o = options;
  if (o.name.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.name = absl::StrCat(host, ":", getpid());
  }
  internal::Worker worker(std::move(channel), o);
  return worker.Run(stats);
}

}  // namespace mmrl::worker
