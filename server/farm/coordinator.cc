#include "server/farm/coordinator.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/server_credentials.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/config.h"
#include "runner/sweep.h"
#include "server/farm/auth.h"
#include "server/farm/codec.h"
#include "server/store/status_macros.h"

namespace mmrl::farm {
namespace {

constexpr size_t kMaxSweepJsonBytes = 1 << 20;
constexpr int kMaxRunsPerCall = 1024;
constexpr int kMaxHeldPerHeartbeat = 4096;
constexpr size_t kMaxNameBytes = 128;
constexpr size_t kMaxReasonBytes = 4096;

// absl and gRPC status codes have the same numbers.
grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

grpc::Status Invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

void ToProto(const SweepProgress& p, v1::SweepStatus* out) {
  out->set_sweep_id(p.sweep_id);
  out->set_name(p.name);
  out->set_runs_total(p.total);
  out->set_runs_pending(p.pending);
  out->set_runs_running(p.running);
  out->set_runs_done(p.done);
  out->set_runs_failed(p.failed);
  out->set_runs_cancelled(p.cancelled);
  out->set_trials_total(p.trials_total);
  out->set_trials_done(p.trials_done);
  for (const std::string& f : p.failures) out->add_failures(f);
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat("cannot read '", path, "'"));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

// ---- Client service ---------------------------------------------------------

class Coordinator::ClientService final : public v1::FarmClient::Service {
 public:
  explicit ClientService(Coordinator* c) : c_(c) {}

  grpc::Status SubmitSweep(grpc::ServerContext* ctx, const v1::SubmitSweepRequest* req,
                           v1::SubmitSweepResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    if (req->sweep_json().size() > kMaxSweepJsonBytes) {
      return Invalid(absl::StrCat("sweep_json has ", req->sweep_json().size(),
                                  " bytes; the limit is ", kMaxSweepJsonBytes));
    }
    absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(req->sweep_json());
    if (!sweep.ok()) return Invalid(std::string(sweep.status().message()));
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
    if (!runs.ok()) return Invalid(std::string(runs.status().message()));
    std::vector<store::PlannedRun> plans;
    plans.reserve(runs->size());
    for (const runner::ExpandedRun& r : *runs) {
      plans.push_back({r.run_key, r.spec.experiment(), r.spec.agent(), r.spec.seed(),
                       r.spec.trials(), runner::ToJson(r.spec)});
    }
    const std::string canonical = runner::CanonicalSweepJson(*sweep);

    std::lock_guard<std::mutex> submit_lock(c_->submit_mu_);
    int64_t sweep_id = 0;
    std::vector<store::RunRow> rows;
    absl::Status status =
        c_->writer_
            ->Submit([&](store::ResultsStore& s) -> absl::Status {
              MMRL_ASSIGN_OR_RETURN(sweep_id, s.EnsureSweep(sweep->name(), canonical, plans));
              MMRL_ASSIGN_OR_RETURN(rows, s.ListRuns(sweep_id));
              return absl::OkStatus();
            })
            .get();
    if (!status.ok()) return ToGrpc(status);
    bool created = false;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      if (!c_->scheduler_.HasSweep(sweep->name())) {
        std::map<std::string, const v1::RunSpec*> by_key;
        for (const runner::ExpandedRun& r : *runs) by_key[r.run_key] = &r.spec;
        std::vector<v1::RunSpec> specs;
        specs.reserve(rows.size());
        for (const store::RunRow& row : rows) specs.push_back(*by_key.at(row.plan.run_key));
        c_->scheduler_.AddSweep({sweep_id, sweep->name(), canonical}, rows, std::move(specs));
        created = true;
      }
    }
    resp->set_sweep_id(sweep_id);
    resp->set_name(sweep->name());
    resp->set_runs(static_cast<int64_t>(rows.size()));
    resp->set_created(created);
    return grpc::Status::OK;
  }

  grpc::Status GetStatus(grpc::ServerContext* ctx, const v1::GetStatusRequest* req,
                         v1::GetStatusResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    if (req->name().size() > kMaxNameBytes) return Invalid("sweep name too long");
    std::lock_guard<std::mutex> lock(c_->mu_);
    if (req->name().empty()) {
      for (const SweepProgress& p : c_->scheduler_.Progress()) ToProto(p, resp->add_sweeps());
    } else {
      std::optional<int64_t> id = c_->scheduler_.SweepId(req->name());
      if (!id) {
        return grpc::Status(grpc::StatusCode::NOT_FOUND,
                            absl::StrCat("no sweep named '", req->name(), "'"));
      }
      ToProto(*c_->scheduler_.Progress(*id), resp->add_sweeps());
    }
    resp->set_workers(c_->scheduler_.LiveWorkers());
    resp->set_uptime_s(static_cast<double>(c_->clock_->NowMs() - c_->started_ms_) / 1000.0);
    return grpc::Status::OK;
  }

  grpc::Status ListSweeps(grpc::ServerContext* ctx, const v1::ListSweepsRequest*,
                          v1::ListSweepsResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    std::lock_guard<std::mutex> lock(c_->mu_);
    for (const SweepProgress& p : c_->scheduler_.Progress()) ToProto(p, resp->add_sweeps());
    return grpc::Status::OK;
  }

  grpc::Status CancelSweep(grpc::ServerContext* ctx, const v1::CancelSweepRequest* req,
                           v1::CancelSweepResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    if (req->name().empty() || req->name().size() > kMaxNameBytes) {
      return Invalid("a sweep name of 1..128 bytes is required");
    }
    int64_t sweep_id = 0;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      std::optional<int64_t> id = c_->scheduler_.SweepId(req->name());
      if (!id) {
        return grpc::Status(grpc::StatusCode::NOT_FOUND,
                            absl::StrCat("no sweep named '", req->name(), "'"));
      }
      sweep_id = *id;
      c_->scheduler_.Cancel(sweep_id);
    }
    int64_t cancelled = 0;
    absl::Status status = c_->writer_
                              ->Submit([&](store::ResultsStore& s) -> absl::Status {
                                MMRL_ASSIGN_OR_RETURN(cancelled, s.CancelRuns(sweep_id));
                                return absl::OkStatus();
                              })
                              .get();
    if (!status.ok()) return ToGrpc(status);
    resp->set_runs_cancelled(cancelled);
    return grpc::Status::OK;
  }

 private:
  Coordinator* c_;
};

// ---- Worker service ---------------------------------------------------------

class Coordinator::WorkerService final : public v1::FarmWorker::Service {
 public:
  explicit WorkerService(Coordinator* c) : c_(c) {}

  grpc::Status Register(grpc::ServerContext* ctx, const v1::RegisterRequest* req,
                        v1::RegisterResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    if (req->name().size() > kMaxNameBytes) return Invalid("worker name longer than 128 bytes");
    if (req->threads() < 1 || req->threads() > 256) {
      return Invalid(absl::StrCat("threads must be in [1, 256], got ", req->threads()));
    }
    const std::vector<std::string> scalars(req->trial_scalar_fields().begin(),
                                           req->trial_scalar_fields().end());
    const std::vector<std::string> modules(req->trial_module_fields().begin(),
                                           req->trial_module_fields().end());
    if (scalars != TrialScalarFields() || modules != TrialModuleFields()) {
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                          "the worker's metric fields differ from the coordinator's; run the "
                          "same mmrl-farm version on both");
    }
    std::lock_guard<std::mutex> lock(c_->mu_);
    resp->set_worker_id(c_->scheduler_.RegisterWorker(req->name()));
    resp->set_lease_ms(c_->options_.scheduler.lease_ms);
    resp->set_heartbeat_ms(std::max<int64_t>(1, c_->options_.scheduler.lease_ms / 4));
    return grpc::Status::OK;
  }

  grpc::Status LeaseRuns(grpc::ServerContext* ctx, const v1::LeaseRunsRequest* req,
                         v1::LeaseRunsResponse* resp) override {
    if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
    if (req->max_runs() < 1 || req->max_runs() > kMaxRunsPerCall) {
      return Invalid(
          absl::StrCat("max_runs must be in [1, ", kMaxRunsPerCall, "], got ", req->max_runs()));
    }
    std::vector<LeaseGrant> grants;
    std::vector<store::LeaseRecord> records;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      grants = c_->scheduler_.Lease(req->worker_id(), req->max_runs());
      for (const LeaseGrant& g : grants) {
        v1::Lease* lease = resp->add_leases();
        lease->set_run_id(g.run_id);
        lease->set_epoch(g.epoch);
        lease->set_run_key(g.run_key);
        *lease->mutable_spec() = *g.spec;
        records.push_back({g.run_id, g.epoch});
      }
    }
    if (grants.empty()) {
      resp->set_retry_after_ms(c_->options_.idle_retry_ms);
      return grpc::Status::OK;
    }
    // The epochs are durable before any worker can use them.
    const absl::Status status =
        c_->writer_->Submit([&](store::ResultsStore& s) { return s.RecordLeases(records); }).get();
    if (!status.ok()) {
      std::lock_guard<std::mutex> lock(c_->mu_);
      c_->scheduler_.UndoLease(grants);
      resp->Clear();
      return ToGrpc(status);
    }
    return grpc::Status::OK;
  }

  grpc::Status StreamMetrics(grpc::ServerContext* ctx, grpc::ServerReader<v1::MetricsBatch>* reader,
                             v1::StreamMetricsResponse* resp) override {
    if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    v1::MetricsBatch batch;
    std::string worker_id;
    std::map<int64_t, bool> rejected;
    int64_t accepted = 0;
    std::vector<TrialMetrics> trials;
    std::vector<ModuleSnapshot> snapshots;
    while (reader->Read(&batch)) {
      if (worker_id.empty()) {
        if (grpc::Status s = CheckWorker(*ctx, batch.worker_id()); !s.ok()) return s;
        worker_id = batch.worker_id();
      } else if (batch.worker_id() != worker_id) {
        return Invalid("worker_id changed within one stream");
      }
      if (batch.runs_size() > kMaxRunsPerCall) {
        return Invalid(absl::StrCat("at most ", kMaxRunsPerCall, " runs per message"));
      }
      for (const v1::RunMetrics& run : batch.runs()) {
        trials.clear();
        snapshots.clear();
        if (absl::Status s = DecodeTrials(run, &trials); !s.ok()) {
          return Invalid(absl::StrCat("run ", run.run_id(), ": ", s.message()));
        }
        if (run.snapshots_size() > kMaxSnapshotsPerMessage) {
          return Invalid(absl::StrCat("run ", run.run_id(), ": more than ", kMaxSnapshotsPerMessage,
                                      " snapshots in one message"));
        }
        for (const v1::Snapshot& snap : run.snapshots()) {
          ModuleSnapshot& out = snapshots.emplace_back();
          if (absl::Status s = DecodeSnapshot(snap, &out); !s.ok()) {
            return Invalid(absl::StrCat("run ", run.run_id(), ": ", s.message()));
          }
        }
        const int n = static_cast<int>(trials.size());
        absl::Status s;
        {
          std::lock_guard<std::mutex> lock(c_->mu_);
          s = c_->scheduler_.AppendMetrics(worker_id, run.run_id(), run.epoch(), std::move(trials),
                                           std::move(snapshots));
        }
        if (absl::IsInvalidArgument(s)) return ToGrpc(s);
        if (!s.ok()) {
          if (!rejected[run.run_id()]) {
            rejected[run.run_id()] = true;
            v1::RunAck* ack = resp->add_rejected();
            ack->set_run_id(run.run_id());
            ack->set_error(std::string(s.message()));
          }
          continue;
        }
        accepted += n;
      }
    }
    resp->set_trials_accepted(accepted);
    return grpc::Status::OK;
  }

  grpc::Status CompleteRun(grpc::ServerContext* ctx, const v1::CompleteRunRequest* req,
                           v1::CompleteRunResponse* resp) override {
    if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
    if (req->runs_size() < 1 || req->runs_size() > kMaxRunsPerCall) {
      return Invalid(absl::StrCat("runs must hold 1..", kMaxRunsPerCall, " entries"));
    }
    std::vector<std::future<absl::Status>> pending(static_cast<size_t>(req->runs_size()));
    std::vector<std::shared_ptr<store::RunResult>> results(pending.size());
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      for (int i = 0; i < req->runs_size(); ++i) {
        const v1::RunRef& ref = req->runs(i);
        v1::RunAck* ack = resp->add_acks();
        ack->set_run_id(ref.run_id());
        absl::StatusOr<store::RunResult> result =
            c_->scheduler_.BeginCommit(req->worker_id(), ref.run_id(), ref.epoch());
        if (!result.ok()) {
          ack->set_error(std::string(result.status().message()));
          continue;
        }
        results[static_cast<size_t>(i)] = std::make_shared<store::RunResult>(std::move(*result));
      }
    }
    // One op per run, queued together so that they share a transaction.
    for (size_t i = 0; i < results.size(); ++i) {
      if (!results[i]) continue;
      std::shared_ptr<store::RunResult> r = results[i];
      pending[i] = c_->writer_->Submit(
          [r](store::ResultsStore& s) { return s.CommitRuns(std::span(r.get(), 1)); });
    }
    for (size_t i = 0; i < results.size(); ++i) {
      if (!results[i]) continue;
      const absl::Status status = pending[i].get();
      {
        std::lock_guard<std::mutex> lock(c_->mu_);
        c_->scheduler_.FinishCommit(results[i]->run_id, status.ok());
      }
      v1::RunAck* ack = resp->mutable_acks(static_cast<int>(i));
      ack->set_ok(status.ok());
      if (!status.ok()) ack->set_error(std::string(status.message()));
    }
    return grpc::Status::OK;
  }

  grpc::Status FailRun(grpc::ServerContext* ctx, const v1::FailRunRequest* req,
                       v1::FailRunResponse* resp) override {
    if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
    if (req->runs_size() < 1 || req->runs_size() > kMaxRunsPerCall) {
      return Invalid(absl::StrCat("runs must hold 1..", kMaxRunsPerCall, " entries"));
    }
    for (const v1::RunFailure& f : req->runs()) {
      if (f.reason().size() > kMaxReasonBytes) {
        return Invalid(
            absl::StrCat("run ", f.run_id(), ": reason longer than ", kMaxReasonBytes, " bytes"));
      }
    }
    std::vector<std::future<absl::Status>> pending(static_cast<size_t>(req->runs_size()));
    std::vector<bool> begun(pending.size(), false);
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      for (int i = 0; i < req->runs_size(); ++i) {
        const v1::RunFailure& f = req->runs(i);
        v1::RunAck* ack = resp->add_acks();
        ack->set_run_id(f.run_id());
        absl::Status s = c_->scheduler_.BeginFail(req->worker_id(), f.run_id(), f.epoch());
        if (!s.ok()) {
          ack->set_error(std::string(s.message()));
          continue;
        }
        begun[static_cast<size_t>(i)] = true;
      }
    }
    for (int i = 0; i < req->runs_size(); ++i) {
      if (!begun[static_cast<size_t>(i)]) continue;
      const int64_t run_id = req->runs(i).run_id();
      const std::string reason = absl::StrCat("worker: ", req->runs(i).reason());
      pending[static_cast<size_t>(i)] = c_->writer_->Submit(
          [run_id, reason](store::ResultsStore& s) { return s.FailRun(run_id, reason); });
    }
    for (int i = 0; i < req->runs_size(); ++i) {
      if (!begun[static_cast<size_t>(i)]) continue;
      const absl::Status status = pending[static_cast<size_t>(i)].get();
      {
        std::lock_guard<std::mutex> lock(c_->mu_);
        c_->scheduler_.FinishFail(req->runs(i).run_id(), status.ok(),
                                  absl::StrCat("worker: ", req->runs(i).reason()));
      }
      resp->mutable_acks(i)->set_ok(status.ok());
      if (!status.ok()) resp->mutable_acks(i)->set_error(std::string(status.message()));
    }
    return grpc::Status::OK;
  }

  grpc::Status Heartbeat(grpc::ServerContext* ctx, const v1::HeartbeatRequest* req,
                         v1::HeartbeatResponse* resp) override {
    if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
    if (req->held_size() > kMaxHeldPerHeartbeat) {
      return Invalid(absl::StrCat("at most ", kMaxHeldPerHeartbeat, " held leases per heartbeat"));
    }
    std::vector<std::pair<int64_t, int64_t>> held;
    for (const v1::RunRef& ref : req->held()) held.emplace_back(ref.run_id(), ref.epoch());
    std::lock_guard<std::mutex> lock(c_->mu_);
    for (int64_t lost : c_->scheduler_.Heartbeat(req->worker_id(), held)) {
      resp->add_lost_run_ids(lost);
    }
    return grpc::Status::OK;
  }

 private:
  // Token, then a known worker id (NOT_FOUND tells the worker to register again).
  grpc::Status CheckWorker(const grpc::ServerContext& ctx, const std::string& worker_id) {
    if (absl::Status s = CheckToken(ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
    if (worker_id.empty() || worker_id.size() > kMaxNameBytes) {
      return Invalid("worker_id of 1..128 bytes is required");
    }
    std::lock_guard<std::mutex> lock(c_->mu_);
    if (!c_->scheduler_.KnowsWorker(worker_id)) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND,
                          absl::StrCat("unknown worker '", worker_id, "'; register again"));
    }
    return grpc::Status::OK;
  }

  Coordinator* c_;
};

// ---- Coordinator --------------------------------------------------------------

Coordinator::Coordinator(CoordinatorOptions options, const Clock* clock,
                         std::unique_ptr<StoreWriter> writer)
    : options_(std::move(options)),
      writer_(std::move(writer)),
      scheduler_(clock, options_.scheduler),
      client_service_(std::make_unique<ClientService>(this)),
      worker_service_(std::make_unique<WorkerService>(this)),
      started_ms_(clock->NowMs()),
      clock_(clock) {}

Coordinator::~Coordinator() { Shutdown(); }

absl::StatusOr<std::unique_ptr<Coordinator>> Coordinator::Open(CoordinatorOptions options,
                                                               const Clock* clock) {
  if (options.db_path.empty()) return absl::InvalidArgumentError("a database path is required");
  if (options.scheduler.lease_ms < 10 || options.scheduler.max_attempts < 1) {
    return absl::InvalidArgumentError("lease_ms must be >= 10 and max_attempts >= 1");
  }
  MMRL_ASSIGN_OR_RETURN(std::unique_ptr<store::ResultsStore> store,
                        store::ResultsStore::Open(options.db_path));
  // The writer's WAL checkpoints run on a thread of their own.
  std::unique_ptr<store::WalCheckpointer> checkpointer;
  if (options.db_path != ":memory:") {
    MMRL_ASSIGN_OR_RETURN(checkpointer, store::WalCheckpointer::Start(options.db_path));
    store->DelegateCheckpoints(checkpointer.get());
  }
  auto writer = std::make_unique<StoreWriter>(std::move(store), std::move(checkpointer));
  std::unique_ptr<Coordinator> c(new Coordinator(std::move(options), clock, std::move(writer)));
  MMRL_RETURN_IF_ERROR(c->Load());
  c->writer_->Start();
  return c;
}

absl::Status Coordinator::Load() {
  store::ResultsStore& store = writer_->store();
  MMRL_RETURN_IF_ERROR(store.RequeueInterrupted().status());
  MMRL_ASSIGN_OR_RETURN(const std::vector<store::SweepRow> sweeps, store.ListSweeps());
  for (const store::SweepRow& sweep : sweeps) {
    MMRL_ASSIGN_OR_RETURN(const std::vector<store::RunRow> rows, store.ListRuns(sweep.sweep_id));
    std::vector<v1::RunSpec> specs(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].status != "pending") continue;
      absl::StatusOr<v1::RunSpec> spec = runner::FromJson(rows[i].plan.config_json);
      if (!spec.ok()) {
        return absl::DataLossError(absl::StrCat(
            "run ", rows[i].run_id, ": stored config does not parse: ", spec.status().message()));
      }
      specs[i] = std::move(*spec);
    }
    scheduler_.AddSweep(sweep, rows, std::move(specs));
  }
  return absl::OkStatus();
}

absl::StatusOr<int> Coordinator::Start() {
  const bool in_process_only = options_.listen.empty();
  if (!in_process_only && options_.token.empty() && !IsLoopbackAddress(options_.listen)) {
    return absl::FailedPreconditionError(
        absl::StrCat("refusing to listen on non-loopback address ", options_.listen,
                     " without a token (--token-file or MMRL_TOKEN_FILE)"));
  }
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (!options_.tls_cert_file.empty() || !options_.tls_key_file.empty()) {
    MMRL_ASSIGN_OR_RETURN(const std::string cert, ReadFile(options_.tls_cert_file));
    MMRL_ASSIGN_OR_RETURN(const std::string key, ReadFile(options_.tls_key_file));
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({key, cert});
    creds = grpc::SslServerCredentials(ssl);
  }
  grpc::ServerBuilder builder;
  int port = 0;
  if (!in_process_only) builder.AddListeningPort(options_.listen, creds, &port);
  builder.SetMaxReceiveMessageSize(options_.max_message_bytes);
  builder.RegisterService(client_service_.get());
  builder.RegisterService(worker_service_.get());
  server_ = builder.BuildAndStart();
  if (!server_ || (port == 0 && !in_process_only)) {
    server_.reset();
    return absl::UnavailableError(absl::StrCat("cannot listen on ", options_.listen));
  }
  ticker_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(ticker_mu_);
    while (!ticker_cv_.wait_for(lock, std::chrono::milliseconds(options_.tick_ms),
                                [this] { return stopping_.load(); })) {
      lock.unlock();
      Tick();
      lock.lock();
    }
  });
  return port;
}

std::shared_ptr<grpc::Channel> Coordinator::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  return server_->InProcessChannel(args);
}

void Coordinator::Tick() {
  std::vector<Expiry> expired;
  {
    std::lock_guard<std::mutex> lock(mu_);
    expired = scheduler_.ExpireLeases();
  }
  if (expired.empty()) return;
  std::vector<std::future<absl::Status>> done;
  for (const Expiry& e : expired) {
    done.push_back(writer_->Submit([e](store::ResultsStore& s) -> absl::Status {
      MMRL_RETURN_IF_ERROR(s.RequeueRun(e.run_id, e.attempts));
      if (e.failed) return s.FailRun(e.run_id, e.error);
      return absl::OkStatus();
    }));
  }
  for (auto& f : done) (void)f.get();  // a failure leaves the row 'running': re-queued on restart
}

bool Coordinator::Idle() {
  std::lock_guard<std::mutex> lock(mu_);
  return scheduler_.Idle();
}

void Coordinator::Shutdown() {
  std::lock_guard<std::mutex> lock(shutdown_mu_);
  if (shut_down_) return;
  shut_down_ = true;
  {
    std::lock_guard<std::mutex> ticker_lock(ticker_mu_);
    stopping_.store(true);
  }
  ticker_cv_.notify_all();
  if (server_) server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  if (ticker_.joinable()) ticker_.join();
  writer_->Stop();
}

}  // namespace mmrl::farm
