#include "server/farm/coordinator.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/server_credentials.h>

#include <chrono>
#include <iostream>
#include <span>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/file.h"
#include "base/status_macros.h"
#include "claims/adaptive.h"
#include "claims/evaluate.h"
#include "google/protobuf/util/message_differencer.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/config.h"
#include "server/farm/auth.h"
#include "server/farm/coordinator_services.h"
#include "server/store/results_reader.h"
#include "server/store/sqlite.h"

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
      options.max_concurrent_submits > kMaxConcurrentSubmitsCap ||
      options.max_json_depth < runner::kMinJsonDepth ||
      options.max_json_depth > runner::kMaxJsonDepthCap) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_runs_per_sweep must be in [1, ", runner::kMaxRunsPerSweep,
        "], max_queued_runs in [1, ", kMaxQueuedRunsCap, "], max_concurrent_submits in [1, ",
        kMaxConcurrentSubmitsCap, "] and max_json_depth in [", runner::kMinJsonDepth, ", ",
        runner::kMaxJsonDepthCap, "]"));
  }
  if (options.max_db_bytes < 0) return absl::InvalidArgumentError("max_db_bytes must be >= 0");
  if (options.scheduler.max_run_bytes < 1 || options.scheduler.max_worker_bytes < 1) {
    return absl::InvalidArgumentError("max_run_bytes and max_worker_bytes must be >= 1");
  }
  MMRL_ASSIGN_OR_RETURN(std::unique_ptr<store::ResultsStore> store,
                        store::ResultsStore::Open(options.db_path));
  if (options.max_db_bytes > 0) MMRL_RETURN_IF_ERROR(store->LimitSize(options.max_db_bytes));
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
    TrackClaims(sweep.sweep_id, sweep.spec_json, /*loaded=*/true);
    MMRL_ASSIGN_OR_RETURN(const std::optional<ProcessProvenance> bound,
                          store.SweepBinding(sweep.sweep_id));
    if (bound) scheduler_.BindSweep(sweep.sweep_id, *bound);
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
    // Every tick_ms, and at once when a settled run left a sweep awaiting its
    // claims' decision (WakeIfDecisionDue): an adaptive sweep's next batch, or
    // its end, does not wait for the next tick.
    while (!stopping_.load()) {
      ticker_cv_.wait_for(lock, std::chrono::milliseconds(options_.tick_ms),
                          [this] { return stopping_.load() || decision_due_; });
      if (stopping_.load()) break;
      decision_due_ = false;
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
  Probe();
  DecideClaims();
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
  for (auto& f : done) {
    // A failure leaves the row 'running': re-queued on restart.
    NoteWriteFailure(f.get(), "re-queueing an expired lease");
  }
}

// ---- Failed writes --------------------------------------------------------------

absl::Status Coordinator::SetMaxDbBytes(int64_t max_bytes) {
  return writer_->Submit([max_bytes](store::ResultsStore& s) { return s.LimitSize(max_bytes); })
      .get();
}

void Coordinator::LogLimited(const std::string& line) {
  std::lock_guard<std::mutex> lock(log_mu_);
  const int64_t now = clock_->NowMs();
  if (now - log_window_ms_ >= 10000) {
    log_window_ms_ = now;
    log_lines_ = 0;
  }
  if (log_lines_ >= kLogBurst) {
    ++log_suppressed_;
    return;
  }
  ++log_lines_;
  std::string text = absl::StrCat("mmrl-coordinator: ", line);
  if (log_suppressed_ > 0) {
    absl::StrAppend(&text, " (", log_suppressed_, " similar line(s) suppressed before this)");
    log_suppressed_ = 0;
  }
  std::cerr << text << std::endl;
}

void Coordinator::LogDegraded(bool entered, std::optional<int64_t> lasted_ms,
                              const std::string& how) {
  if (entered) {
    std::string cause;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (scheduler_.degraded()) cause = scheduler_.degraded()->cause;
    }
    std::cerr << "mmrl-coordinator: degraded: the store cannot write (" << how << "): " << cause
              << "; no new leases until a write succeeds (probing every "
              << options_.scheduler.degraded_probe_ms << " ms)" << std::endl;
  }
  if (lasted_ms) {
    std::cerr << "mmrl-coordinator: the store can write again (" << how << ") after "
              << absl::StrFormat("%.1f", static_cast<double>(*lasted_ms) / 1000.0)
              << " s degraded; leasing resumes" << std::endl;
  }
}

void Coordinator::NoteWriteFailure(const absl::Status& status, const std::string& what) {
  if (store::ClassifyWriteFailure(status) != store::WriteFailure::kStore) return;
  bool entered = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    entered = scheduler_.EnterDegraded(std::string(status.message()));
  }
  if (entered) LogDegraded(true, std::nullopt, what);
}

void Coordinator::Settle(const std::vector<CommitVerdict>& verdicts) {
  std::vector<std::future<absl::Status>> done;
  for (const CommitVerdict& v : verdicts) {
    using Kind = CommitVerdict::Kind;
    if (v.entered_degraded) {
      LogDegraded(true, std::nullopt, absl::StrCat("committing run ", v.run_key));
    }
    if (v.left_degraded) {
      LogDegraded(false, v.degraded_ms, absl::StrCat("run ", v.run_key, " committed"));
    }
    if (v.kind != Kind::kRetry && v.kind != Kind::kFailed) continue;
    LogLimited(absl::StrCat(
        "run ", v.run_key, " (id ", v.run_id, ", epoch ", v.epoch, ") from worker ", v.worker,
        ": commit failed, attempt ", v.attempts, " of ", options_.scheduler.max_attempts,
        v.kind == Kind::kFailed ? ", the run is failed" : ", re-queued", ": ", v.cause));
    // As an expiry: the attempt count (and the failure) outlive a restart.
    done.push_back(writer_->Submit([v](store::ResultsStore& s) -> absl::Status {
      MMRL_RETURN_IF_ERROR(s.RequeueRun(v.run_id, v.attempts));
      if (v.kind == Kind::kFailed) return s.FailRun(v.run_id, v.error);
      return absl::OkStatus();
    }));
  }
  for (auto& f : done) NoteWriteFailure(f.get(), "recording a failed commit");
  std::set<int64_t> sweeps;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const CommitVerdict& v : verdicts) {
      for (int64_t id : scheduler_.SweepsOf(v.run_id)) sweeps.insert(id);
    }
  }
  WakeIfDecisionDue(sweeps);
}

void Coordinator::WakeIfDecisionDue(const std::set<int64_t>& sweep_ids) {
  bool due = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (int64_t id : sweep_ids) due = due || AwaitsDecision(id);
  }
  if (!due) return;
  {
    std::lock_guard<std::mutex> lock(ticker_mu_);
    decision_due_ = true;
  }
  ticker_cv_.notify_all();
}

void Coordinator::Probe() {
  std::optional<std::vector<ParkedCommit>> parked;
  {
    std::lock_guard<std::mutex> lock(mu_);
    parked = scheduler_.TakeProbe();
  }
  if (!parked) return;
  if (parked->empty()) {  // nothing to retry: the smallest write
    const absl::Status s =
        writer_->Submit([](store::ResultsStore& st) { return st.ProbeWrite(); }).get();
    if (!s.ok()) return;  // still degraded
    std::optional<int64_t> lasted;
    {
      std::lock_guard<std::mutex> lock(mu_);
      lasted = scheduler_.LeaveDegraded();
    }
    LogDegraded(false, lasted, "a probe write succeeded");
    return;
  }
  std::vector<std::future<absl::Status>> pending;
  for (const ParkedCommit& p : *parked) {
    const RunResult* r = p.result.get();
    pending.push_back(
        writer_->Submit([r](store::ResultsStore& s) { return s.CommitRuns(std::span(r, 1)); }));
  }
  std::vector<CommitVerdict> verdicts;
  for (size_t i = 0; i < pending.size(); ++i) {
    const absl::Status status = pending[i].get();
    std::lock_guard<std::mutex> lock(mu_);
    verdicts.push_back(scheduler_.FinishCommit((*parked)[i].run_id, status, (*parked)[i].result,
                                               (*parked)[i].names));
  }
  Settle(verdicts);
}

bool Coordinator::Idle() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!scheduler_.Idle()) return false;
  for (const auto& [id, state] : claims_) {
    if (AwaitsDecision(id)) return false;
  }
  return true;
}

// ---- Claims and adaptive seeds --------------------------------------------------

void Coordinator::TrackClaims(int64_t sweep_id, const std::string& spec_json, bool loaded) {
  // A spec this build cannot read states no claims it could decide.
  absl::StatusOr<v1::Sweep> spec = runner::ParseSweepJson(spec_json);
  if (!spec.ok() || spec->claims().empty()) return;
  SweepClaimsState& state = claims_[sweep_id];
  // A changed spec (grown, or its max raised) is decided again; its last
  // decision is shown until then.
  if (!google::protobuf::util::MessageDifferencer::Equals(state.spec, *spec)) {
    state.spec = *std::move(spec);
    state.decided_done = -1;
  }
  if (loaded && !options_.decide_loaded_claims) {
    // Taken as decided at its done runs until they change or it is submitted.
    if (const std::optional<SweepProgress> p = scheduler_.Progress(sweep_id)) {
      state.decided_done = p->done;
      state.deferred = true;
    }
  } else if (!loaded && state.deferred) {
    state.deferred = false;
    state.decided_done = -1;  // submitted again: what its submitter waits for
  }
}

bool Coordinator::AwaitsDecision(int64_t sweep_id) const {
  auto it = claims_.find(sweep_id);
  if (it == claims_.end()) return false;
  const std::optional<SweepProgress> p = scheduler_.Progress(sweep_id);
  return p && p->pending == 0 && p->running == 0 && p->done != it->second.decided_done;
}

struct Coordinator::Decisions {
  // Opened at the first decision and kept: without a transaction of its own
  // each of its reads sees the store's latest commit (2 ms an open).
  std::unique_ptr<store::ResultsReader> reader;
  std::map<int64_t, claims::DecisionCache> by_sweep;  // by sweep id
};

void Coordinator::DecideClaims() {
  std::lock_guard<std::mutex> deciding(decide_mu_);
  if (decisions_ == nullptr) decisions_ = std::make_unique<Decisions>();
  std::vector<std::pair<int64_t, v1::Sweep>> due;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [id, state] : claims_) {
      if (AwaitsDecision(id)) due.emplace_back(id, state.spec);
    }
  }
  for (const auto& [id, spec] : due) {
    int64_t done = -1;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (const std::optional<SweepProgress> p = scheduler_.Progress(id)) done = p->done;
    }
    // On the ticker thread, through a reader of its own: the writer goes on.
    std::vector<v1::ClaimState> states;
    std::optional<claims::SeedBatch> batch;
    absl::Status status = [&]() -> absl::Status {
      std::unique_ptr<store::ResultsReader>& reader = decisions_->reader;
      if (reader == nullptr) {
        MMRL_ASSIGN_OR_RETURN(reader, store::ResultsReader::Open(options_.db_path));
      }
      MMRL_ASSIGN_OR_RETURN(
          std::optional<claims::SweepClaims> decided,
          claims::EvaluateSweepClaims(*reader, spec.name(), &decisions_->by_sweep[id]));
      if (!decided) return absl::OkStatus();
      states = claims::ClaimStates(*decided);
      if (decided->runs_not_done > 0 || !claims::HasAdaptiveSeeds(spec)) return absl::OkStatus();
      MMRL_ASSIGN_OR_RETURN(batch, claims::NextSeedBatch(spec, *decided));
      return absl::OkStatus();
    }();
    if (!status.ok()) decisions_->reader.reset();  // the next decision opens a fresh one
    if (status.ok() && batch) {
      // Planned like a resubmission: durable first, then queued.
      std::lock_guard<std::mutex> submit_lock(submit_mu_);
      absl::StatusOr<store::SweepPlan> plan =
          store::SweepPlan::Expand(batch->grown, options_.max_runs_per_sweep);
      bool created = false;
      status = plan.ok() ? RecordAndQueue(*plan, &created).status() : plan.status();
      if (status.ok()) {
        for (const std::string& line : batch->lines) {
          LogLimited(absl::StrCat("sweep ", spec.name(), ": claims undecided, adding ", line));
        }
      }
    }
    std::lock_guard<std::mutex> lock(mu_);
    SweepClaimsState& state = claims_[id];
    state.claims = std::move(states);
    if (!status.ok() || !batch) {
      // Decided at this many runs (or not decidable: said once, not retried
      // every tick; a resubmission or a restart decides again).
      state.decided_done = done;
      if (!status.ok()) {
        LogLimited(absl::StrCat("sweep ", spec.name(),
                                ": its claims could not be decided: ", status.message()));
      }
    }
  }
}

std::string Coordinator::Fence(const std::string& sweep, const ProcessProvenance* build,
                               const std::string& who) {
  std::lock_guard<std::mutex> lock(mu_);
  return scheduler_.Fence(sweep, build, who);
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
