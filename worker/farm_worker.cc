#include "worker/farm_worker.h"

#include <grpcpp/grpcpp.h>
#include <tbb/task_arena.h>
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
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/execute.h"
#include "server/farm/auth.h"
#include "server/farm/codec.h"
#include "worker/bounded_queue.h"

namespace mmrl::worker {
namespace {

using SteadyTime = std::chrono::steady_clock::time_point;

struct Outcome {
  int64_t run_id = 0;
  int64_t epoch = 0;
  absl::StatusOr<store::RunResult> result;
};

absl::Status FromGrpc(const grpc::Status& s) {
  if (s.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

bool Transient(const absl::Status& s) {
  return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s) || absl::IsAborted(s) ||
         absl::IsCancelled(s) || absl::IsInternal(s) || absl::IsUnknown(s);
}

class Backoff {
 public:
  explicit Backoff(int64_t max_ms) : max_ms_(max_ms), rng_(std::random_device{}()) {}
  void Reset() { ms_ = 0; }
  // Sleeps 25 ms, then doubling up to the cap, with +-25% jitter.
  void Sleep() {
    ms_ = ms_ == 0 ? 25 : std::min(max_ms_, 2 * ms_);
    std::uniform_int_distribution<int64_t> jitter(-ms_ / 4, ms_ / 4);
    std::this_thread::sleep_for(std::chrono::milliseconds(ms_ + jitter(rng_)));
  }

 private:
  int64_t max_ms_;
  int64_t ms_ = 0;
  std::mt19937_64 rng_;
};

class Worker {
 public:
  Worker(std::shared_ptr<grpc::Channel> channel, const FarmWorkerOptions& options)
      : stub_(v1::FarmWorker::NewStub(channel)),
        options_(options),
        cap_(options.max_leased > 0 ? options.max_leased : options.threads),
        outcomes_(static_cast<size_t>(cap_)),
        backoff_(options.max_backoff_ms) {}

  absl::Status Run(FarmWorkerStats* stats);

 private:
  bool Stopping() const { return options_.stop != nullptr && options_.stop->load(); }
  std::unique_ptr<grpc::ClientContext> Context() const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(options_.rpc_timeout_ms));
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

  std::unique_ptr<v1::FarmWorker::Stub> stub_;
  const FarmWorkerOptions options_;
  const int cap_;
  std::unique_ptr<tbb::task_arena> arena_;
  BoundedQueue<Outcome> outcomes_;
  Backoff backoff_;
  SteadyTime last_contact_ = std::chrono::steady_clock::now();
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

absl::Status Worker::Register() {
  for (;;) {
    v1::RegisterRequest req;
    req.set_name(options_.name);
    req.set_threads(options_.threads);
    for (const std::string& f : farm::TrialScalarFields()) req.add_trial_scalar_fields(f);
    for (const std::string& f : farm::TrialModuleFields()) req.add_trial_module_fields(f);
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
  if (options_.give_up_after_ms > 0 && std::chrono::steady_clock::now() - last_contact_ >
                                           std::chrono::milliseconds(options_.give_up_after_ms)) {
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
  for (v1::Lease& lease : *resp.mutable_leases()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      held_[lease.run_id()] = lease.epoch();
    }
    auto spec = std::make_shared<v1::RunSpec>(std::move(*lease.mutable_spec()));
    const int64_t run_id = lease.run_id(), epoch = lease.epoch();
    arena_->enqueue([this, spec, run_id, epoch] {
      Outcome out;
      out.run_id = run_id;
      out.epoch = epoch;
      out.result = runner::ExecuteRun(*spec);
      if (out.result.ok()) out.result->run_id = run_id;
      outcomes_.Push(std::move(out));  // capacity == runs held: never blocks
    });
  }
  return resp.leases().empty() ? std::max<int64_t>(1, resp.retry_after_ms()) : 0;
}

absl::Status Worker::StreamAndComplete(std::vector<Outcome*>& ok, std::set<int64_t>* rejected,
                                       std::set<int64_t>* acked) {
  std::string worker_id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    worker_id = worker_id_;
  }
  // Stream every trial, many per message.
  {
    auto ctx = Context();
    v1::StreamMetricsResponse resp;
    std::unique_ptr<grpc::ClientWriter<v1::MetricsBatch>> writer =
        stub_->StreamMetrics(ctx.get(), &resp);
    v1::MetricsBatch msg;
    msg.set_worker_id(worker_id);
    int rows = 0;
    bool write_ok = true;
    auto flush = [&] {
      if (msg.runs_size() == 0) return;
      write_ok = write_ok && writer->Write(msg);
      msg.clear_runs();
      rows = 0;
    };
    for (Outcome* o : ok) {
      const store::RunResult& r = *o->result;
      const size_t n = r.trials.size();
      const size_t chunk = static_cast<size_t>(std::max(1, options_.trials_per_message));
      for (size_t begin = 0; begin < n && write_ok; begin += chunk) {
        const size_t end = std::min(n, begin + chunk);
        v1::RunMetrics* m = msg.add_runs();
        m->set_run_id(o->run_id);
        m->set_epoch(o->epoch);
        farm::EncodeTrials(std::span(r.trials).subspan(begin, end - begin), m);
        rows += static_cast<int>(end - begin);
        stats_.trials_sent += static_cast<int64_t>(end - begin);
        if (rows >= options_.trials_per_message) flush();
      }
      // Snapshots after the trials, in snapshot-only entries.
      for (size_t begin = 0; begin < r.snapshots.size();
           begin += static_cast<size_t>(farm::kMaxSnapshotsPerMessage)) {
        v1::RunMetrics* m = msg.add_runs();
        m->set_run_id(o->run_id);
        m->set_epoch(o->epoch);
        const size_t end = std::min(r.snapshots.size(),
                                    begin + static_cast<size_t>(farm::kMaxSnapshotsPerMessage));
        for (size_t k = begin; k < end; ++k)
          farm::EncodeSnapshot(r.snapshots[k], m->add_snapshots());
        flush();
      }
    }
    flush();
    if (write_ok) writer->WritesDone();
    const absl::Status s = FromGrpc(writer->Finish());
    if (!s.ok()) return s;
    for (const v1::RunAck& ack : resp.rejected()) rejected->insert(ack.run_id());
  }
  // Then commit them, acknowledged only once durable.
  v1::CompleteRunRequest req;
  req.set_worker_id(worker_id);
  for (Outcome* o : ok) {
    if (rejected->count(o->run_id) > 0) continue;
    v1::RunRef* ref = req.add_runs();
    ref->set_run_id(o->run_id);
    ref->set_epoch(o->epoch);
  }
  if (req.runs_size() == 0) return absl::OkStatus();
  v1::CompleteRunResponse resp;
  const absl::Status s = FromGrpc(stub_->CompleteRun(Context().get(), req, &resp));
  if (!s.ok()) return s;
  for (const v1::RunAck& ack : resp.acks()) {
    (ack.ok() ? acked : rejected)->insert(ack.run_id());
  }
  return absl::OkStatus();
}

void Worker::Report(std::vector<Outcome>& batch) {
  std::vector<Outcome*> ok, failed;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (Outcome& o : batch) {
      if (lost_.count(o.run_id) > 0) {
        ++stats_.runs_rejected;  // the coordinator already took it back
        continue;
      }
      (o.result.ok() ? ok : failed).push_back(&o);
    }
  }
  std::set<int64_t> rejected, acked;
  while (!ok.empty()) {
    rejected.clear();
    acked.clear();
    const absl::Status s = StreamAndComplete(ok, &rejected, &acked);
    if (s.ok()) {
      backoff_.Reset();
      last_contact_ = std::chrono::steady_clock::now();
      stats_.runs_completed += static_cast<int64_t>(acked.size());
      stats_.runs_rejected += static_cast<int64_t>(rejected.size());
      break;
    }
    if (!HandleFailure(s)) {
      std::cerr << "mmrl-worker: dropping " << ok.size() << " finished run(s): " << s << "\n";
      break;
    }
    bool reregister = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reregister = need_register_;
    }
    if (reregister) {
      if (!Register().ok()) break;
      stats_.runs_rejected += static_cast<int64_t>(ok.size());
      break;  // the leases died with the old registration
    }
  }
  while (!failed.empty()) {
    v1::FailRunRequest req;
    {
      std::lock_guard<std::mutex> lock(mu_);
      req.set_worker_id(worker_id_);
    }
    for (Outcome* o : failed) {
      v1::RunFailure* f = req.add_runs();
      f->set_run_id(o->run_id);
      f->set_epoch(o->epoch);
      f->set_reason(std::string(o->result.status().message()).substr(0, 4000));
    }
    v1::FailRunResponse resp;
    const absl::Status s = FromGrpc(stub_->FailRun(Context().get(), req, &resp));
    if (s.ok()) {
      for (const v1::RunAck& ack : resp.acks())
        (ack.ok() ? stats_.runs_failed : stats_.runs_rejected)++;
      break;
    }
    if (!HandleFailure(s)) break;
    bool reregister = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reregister = need_register_;
    }
    if (reregister) {
      if (Register().ok()) stats_.runs_rejected += static_cast<int64_t>(failed.size());
      break;
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (const Outcome& o : batch) {
    held_.erase(o.run_id);
    lost_.erase(o.run_id);
  }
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
  if (options_.threads < 1 || options_.threads > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("threads must be in [1, 256], got ", options_.threads));
  }
  if (absl::Status s = Register(); !s.ok()) return s;
  arena_ = std::make_unique<tbb::task_arena>(options_.threads);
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
    if ((Stopping() || !status.ok()) && held == 0) break;
    if (reregister && !Stopping()) {
      if (absl::Status s = Register(); !s.ok()) {
        status = s;
        if (held == 0) break;
      }
    }
    // Short waits: a stop request is noticed within 20 ms.
    int64_t wait_ms = 20;
    if (!Stopping() && status.ok() && held < static_cast<size_t>(cap_)) {
      absl::StatusOr<int64_t> retry = LeaseAndStart(cap_ - static_cast<int>(held));
      if (retry.ok()) {
        wait_ms = std::min<int64_t>(*retry, 20);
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
    if (!outcomes_.PopFor(std::chrono::milliseconds(wait_ms), &next)) continue;
    batch.push_back(std::move(next));
    while (outcomes_.PopFor(std::chrono::milliseconds(0), &next)) batch.push_back(std::move(next));
    Report(batch);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    finished_ = true;
  }
  cv_.notify_all();
  heartbeat.join();
  arena_.reset();
  if (stats != nullptr) *stats = stats_;
  return status;
}

}  // namespace

absl::Status RunFarmWorker(std::shared_ptr<grpc::Channel> channel, const FarmWorkerOptions& options,
                           FarmWorkerStats* stats) {
  FarmWorkerOptions o = options;
  if (o.name.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.name = absl::StrCat(host, ":", getpid());
  }
  Worker worker(std::move(channel), o);
  return worker.Run(stats);
}

}  // namespace mmrl::worker
