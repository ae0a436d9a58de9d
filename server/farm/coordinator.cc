#include "server/farm/coordinator.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/server_credentials.h>

#include <chrono>

#include "absl/strings/str_cat.h"
#include "base/file.h"
#include "base/status_macros.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/config.h"
#include "server/farm/auth.h"
#include "server/farm/coordinator_services.h"

namespace mmrl::farm {

// ---- Coordinator --------------------------------------------------------------

Coordinator::Coordinator(CoordinatorOptions options, const Clock* clock,
                         std::unique_ptr<StoreWriter> writer)
    : options_(std::move(options)),
      writer_(std::move(writer)),
      scheduler_(clock, options_.scheduler),
      submit_admission_(options_.max_concurrent_submits),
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
  if (options.scheduler.leases_per_thread < 1 || options.scheduler.max_leases_per_worker < 1 ||
      options.scheduler.max_leases_per_worker > kMaxHeldPerHeartbeat) {
    return absl::InvalidArgumentError(
        absl::StrCat("leases_per_thread must be >= 1 and max_leases_per_worker in [1, ",
                     kMaxHeldPerHeartbeat, "]"));
  }
  if (options.max_runs_per_sweep < 1 || options.max_runs_per_sweep > runner::kMaxRunsPerSweep ||
      options.max_queued_runs < 1 || options.max_queued_runs > kMaxQueuedRunsCap ||
      options.max_concurrent_submits < 1 ||
      options.max_concurrent_submits > kMaxConcurrentSubmitsCap) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_runs_per_sweep must be in [1, ", runner::kMaxRunsPerSweep,
                     "], max_queued_runs in [1, ", kMaxQueuedRunsCap,
                     "] and max_concurrent_submits in [1, ", kMaxConcurrentSubmitsCap, "]"));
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
