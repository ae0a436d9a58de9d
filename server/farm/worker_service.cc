// The coordinator's worker service: register, lease runs, stream metrics,
// complete or fail runs, heartbeat. Every write is fenced by the caller's
// lease (worker id and epoch) and acknowledged only after its commit.
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <future>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "server/farm/auth.h"
#include "server/farm/codec.h"
#include "server/farm/coordinator_services.h"
#include "server/farm/malloc_tuning.h"

namespace mmrl::farm {

grpc::Status Coordinator::WorkerService::Register(grpc::ServerContext* ctx,
                                                  const v1::RegisterRequest* req,
                                                  v1::RegisterResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  if (req->name().size() > kMaxNameBytes) return Invalid("worker name longer than 128 bytes");
  if (req->threads() < 1 || req->threads() > 256) {
    return Invalid(absl::StrCat("threads must be in [1, 256], got ", req->threads()));
  }
  const std::vector<std::string> scalars(req->trial_scalar_fields().begin(),
                                         req->trial_scalar_fields().end());
  const std::vector<std::string> modules(req->trial_module_fields().begin(),
                                         req->trial_module_fields().end());
  const std::vector<std::string> epochs(req->trial_epoch_fields().begin(),
                                        req->trial_epoch_fields().end());
  if (scalars != TrialScalarFields() || modules != TrialModuleFields() ||
      epochs != TrialEpochFields()) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        "the worker's metric fields differ from the coordinator's; run the "
                        "same mmrl-farm version on both");
  }
  std::shared_ptr<const ProcessProvenance> build;
  if (req->has_build()) {
    absl::StatusOr<std::shared_ptr<const ProcessProvenance>> decoded = DecodeBuild(req->build());
    if (!decoded.ok()) return Invalid(std::string(decoded.status().message()));
    build = std::move(*decoded);
  }
  std::lock_guard<std::mutex> lock(c_->mu_);
  resp->set_worker_id(c_->scheduler_.RegisterWorker(req->name(), req->threads(), build));
  resp->set_lease_ms(c_->options_.scheduler.lease_ms);
  resp->set_heartbeat_ms(std::max<int64_t>(1, c_->options_.scheduler.lease_ms / 4));
  return grpc::Status::OK;
}

grpc::Status Coordinator::WorkerService::LeaseRuns(grpc::ServerContext* ctx,
                                                   const v1::LeaseRunsRequest* req,
                                                   v1::LeaseRunsResponse* resp) {
  if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
  if (req->max_runs() < 1 || req->max_runs() > kMaxRunsPerCall) {
    return Invalid(
        absl::StrCat("max_runs must be in [1, ", kMaxRunsPerCall, "], got ", req->max_runs()));
  }
  std::vector<LeaseGrant> grants;
  std::vector<store::LeaseRecord> records;
  // While degraded no lease is granted: the answer says why and when to ask
  // again (an answer, not UNAVAILABLE: the coordinator is up, and a worker
  // must not take it for dead).
  auto degraded = [&] {
    std::lock_guard<std::mutex> lock(c_->mu_);
    if (!c_->scheduler_.degraded()) return false;
    resp->Clear();
    resp->set_retry_after_ms(c_->options_.scheduler.degraded_probe_ms);
    ToProto(*c_->scheduler_.degraded(), *c_->clock_, resp->mutable_degraded());
    return true;
  };
  std::string refused;  // the version fence's reason, when it leaves nothing to lease
  {
    std::lock_guard<std::mutex> lock(c_->mu_);
    grants = c_->scheduler_.Lease(req->worker_id(), req->max_runs(), &refused);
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
    if (degraded()) return grpc::Status::OK;
    if (!refused.empty()) {
      std::cerr << "mmrl-coordinator: refused worker " << req->worker_id() << ": " << refused
                << "\n";
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, refused);
    }
    resp->set_retry_after_ms(c_->options_.idle_retry_ms);
    return grpc::Status::OK;
  }
  // The epochs are durable before any worker can use them.
  const absl::Status status =
      c_->writer_->Submit([&](store::ResultsStore& s) { return s.RecordLeases(records); }).get();
  if (!status.ok()) {
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      c_->scheduler_.UndoLease(grants);
      resp->Clear();
    }
    c_->NoteWriteFailure(status, "recording leases");
    if (degraded()) return grpc::Status::OK;
    return ToGrpc(status);
  }
  return grpc::Status::OK;
}

namespace {

// A refused message (its decoded entries already dropped): a large one's
// memory goes back to the system now, outside the scheduler's lock (the
// farm's malloc tuning would keep up to 64 MB of it per arena, and a sender
// of such messages would leave a few hundred MB behind).
void ReleaseRefused(v1::MetricsBatch* batch, const std::vector<int64_t>& bytes) {
  int64_t total = 0;
  for (int64_t b : bytes) total += b;
  v1::MetricsBatch().Swap(batch);  // frees its fields
  if (total >= static_cast<int64_t>(kTrimThresholdBytes / 4)) malloc_trim(0);
}

}  // namespace

grpc::Status Coordinator::WorkerService::StreamMetrics(grpc::ServerContext* ctx,
                                                       grpc::ServerReader<v1::MetricsBatch>* reader,
                                                       v1::StreamMetricsResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  v1::MetricsBatch batch;
  std::string worker_id;
  std::map<int64_t, bool> rejected;
  int64_t accepted = 0;
  auto reject = [&](int64_t run_id, const absl::Status& s) {
    if (rejected[run_id]) return;
    rejected[run_id] = true;
    v1::RunAck* ack = resp->add_rejected();
    ack->set_run_id(run_id);
    ack->set_error(std::string(s.message()));
  };
  // One entry of a message whose lease was checked, then decoded.
  struct Entry {
    const v1::RunMetrics* run = nullptr;
    std::shared_ptr<NameTable> names;  // the lease's; keeps `trials`' names alive
    std::vector<TrialMetrics> trials;
    std::vector<ModuleSnapshot> snapshots;
    std::vector<TrialEpoch> epochs;
  };
  std::vector<Entry> entries;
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
    // What each entry would cost to buffer, from its sizes alone.
    std::vector<int64_t> bytes;
    bytes.reserve(static_cast<size_t>(batch.runs_size()));
    for (const v1::RunMetrics& run : batch.runs()) bytes.push_back(BufferedBytes(run));
    // The leases first: nothing of an entry that is not the sender's current
    // lease is decoded or interned; nor of a message that would exceed its
    // run's or its worker's buffer budget (checked again when appending).
    entries.clear();
    absl::Status room;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      std::vector<Scheduler::Room> rooms;
      for (int i = 0; i < batch.runs_size(); ++i) {
        const v1::RunMetrics& run = batch.runs(i);
        absl::StatusOr<std::shared_ptr<NameTable>> names =
            c_->scheduler_.LeaseNames(worker_id, run.run_id(), run.epoch());
        if (!names.ok()) {
          reject(run.run_id(), names.status());
          continue;
        }
        Entry& e = entries.emplace_back();
        e.run = &run;
        e.names = std::move(*names);
        // A resent stream starts the run over: its first trial, or the
        // epochs of a run recorded as epochs (they come with its one trial).
        rooms.push_back(
            {run.run_id(), bytes[static_cast<size_t>(i)],
             run.num_trials() > 0 && (run.first_trial() == 1 || run.epochs_size() > 0)});
      }
      room = c_->scheduler_.CheckRoom(worker_id, rooms);
    }
    if (!room.ok()) {
      entries.clear();
      ReleaseRefused(&batch, bytes);
      return ToGrpc(room);
    }
    // Then decode, outside the lock; a malformed entry, or one over its run's
    // name limit, fails the call before anything of the message is buffered.
    grpc::Status decoded = grpc::Status::OK;
    for (Entry& e : entries) {
      const v1::RunMetrics& run = *e.run;
      if (absl::Status s = DecodeTrials(run, e.names.get(), &e.trials); !s.ok()) {
        decoded = grpc::Status(absl::IsResourceExhausted(s) ? grpc::StatusCode::RESOURCE_EXHAUSTED
                                                            : grpc::StatusCode::INVALID_ARGUMENT,
                               absl::StrCat("run ", run.run_id(), ": ", s.message()));
        break;
      }
      if (absl::Status s = DecodeEpochs(run, &e.epochs); !s.ok()) {
        decoded = Invalid(absl::StrCat("run ", run.run_id(), ": ", s.message()));
        break;
      }
      if (run.snapshots_size() > kMaxSnapshotsPerMessage) {
        decoded = Invalid(absl::StrCat("run ", run.run_id(), ": more than ",
                                       kMaxSnapshotsPerMessage, " snapshots in one message"));
        break;
      }
      for (const v1::Snapshot& snap : run.snapshots()) {
        ModuleSnapshot& out = e.snapshots.emplace_back();
        if (absl::Status s = DecodeSnapshot(snap, &out); !s.ok()) {
          decoded = Invalid(absl::StrCat("run ", run.run_id(), ": ", s.message()));
          break;
        }
      }
      if (!decoded.ok()) break;
    }
    if (!decoded.ok()) {
      entries.clear();
      ReleaseRefused(&batch, bytes);
      return decoded;
    }
    // Then checked against the runs' rules and budgets and buffered, all of
    // the message or (INVALID_ARGUMENT, RESOURCE_EXHAUSTED) none of it; an
    // entry whose lease ended meanwhile is rejected alone.
    std::vector<Scheduler::MetricsAppend> appends(entries.size());
    for (size_t i = 0; i < entries.size(); ++i) {
      appends[i].run_id = entries[i].run->run_id();
      appends[i].epoch = entries[i].run->epoch();
      appends[i].trials = std::move(entries[i].trials);
      appends[i].snapshots = std::move(entries[i].snapshots);
      appends[i].epochs = std::move(entries[i].epochs);
    }
    std::vector<int64_t> trials(appends.size());
    for (size_t i = 0; i < appends.size(); ++i) {
      trials[i] = static_cast<int64_t>(appends[i].trials.size());
    }
    absl::Status appended;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      appended = c_->scheduler_.AppendBatch(worker_id, appends);
      for (size_t i = 0; appended.ok() && i < appends.size(); ++i) {
        if (!appends[i].lease.ok()) {
          reject(appends[i].run_id, appends[i].lease);
          continue;
        }
        accepted += trials[i];
      }
    }
    if (!appended.ok()) {
      appends.clear();
      entries.clear();
      ReleaseRefused(&batch, bytes);
      return ToGrpc(appended);
    }
  }
  resp->set_trials_accepted(accepted);
  return grpc::Status::OK;
}

grpc::Status Coordinator::WorkerService::CompleteRun(grpc::ServerContext* ctx,
                                                     const v1::CompleteRunRequest* req,
                                                     v1::CompleteRunResponse* resp) {
  if (grpc::Status s = CheckWorker(*ctx, req->worker_id()); !s.ok()) return s;
  if (req->runs_size() < 1 || req->runs_size() > kMaxRunsPerCall) {
    return Invalid(absl::StrCat("runs must hold 1..", kMaxRunsPerCall, " entries"));
  }
  for (const v1::RunRef& ref : req->runs()) {
    if (ref.started_unix_ms() < 0 || ref.finished_unix_ms() < ref.started_unix_ms() ||
        !(ref.duration_s() >= 0) || !std::isfinite(ref.duration_s())) {
      return Invalid(absl::StrCat("run ", ref.run_id(), ": bad timing (started_unix_ms ",
                                  ref.started_unix_ms(), ", finished_unix_ms ",
                                  ref.finished_unix_ms(), ", duration_s ", ref.duration_s(),
                                  "): need 0 <= started <= finished and duration >= 0"));
    }
  }
  std::vector<std::future<absl::Status>> pending(static_cast<size_t>(req->runs_size()));
  // The name tables that the results' metric names point into (declared
  // first: they outlive the results).
  std::vector<std::shared_ptr<const NameTable>> names(pending.size());
  std::vector<std::shared_ptr<RunResult>> results(pending.size());
  {
    std::lock_guard<std::mutex> lock(c_->mu_);
    for (int i = 0; i < req->runs_size(); ++i) {
      const v1::RunRef& ref = req->runs(i);
      v1::RunAck* ack = resp->add_acks();
      ack->set_run_id(ref.run_id());
      absl::StatusOr<RunResult> result = c_->scheduler_.BeginCommit(
          req->worker_id(), ref.run_id(), ref.epoch(), &names[static_cast<size_t>(i)]);
      if (!result.ok()) {
        ack->set_error(std::string(result.status().message()));
        continue;
      }
      result->provenance = c_->scheduler_.WorkerProvenance(req->worker_id());
      if (ref.started_unix_ms() > 0) {  // else an older worker: no timing
        result->provenance.started_unix_ms = ref.started_unix_ms();
        result->provenance.finished_unix_ms = ref.finished_unix_ms();
        result->provenance.duration_s = ref.duration_s();
      }
      results[static_cast<size_t>(i)] = std::make_shared<RunResult>(std::move(*result));
    }
  }
  // One op per run, queued together so that they share a transaction.
  for (size_t i = 0; i < results.size(); ++i) {
    if (!results[i]) continue;
    // By pointer: this handler waits for every op below, so `results` outlives
    // them, and the run's rows are freed here rather than on the writer thread.
    const RunResult* r = results[i].get();
    pending[i] =
        c_->writer_->Submit([r](store::ResultsStore& s) { return s.CommitRuns(std::span(r, 1)); });
  }
  std::vector<CommitVerdict> verdicts;
  for (size_t i = 0; i < results.size(); ++i) {
    if (!results[i]) continue;
    const absl::Status status = pending[i].get();
    CommitVerdict v;
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      // A store that cannot write parks the result (and its names) for the probe.
      v = c_->scheduler_.FinishCommit(results[i]->run_id, status, results[i], names[i]);
    }
    v1::RunAck* ack = resp->mutable_acks(static_cast<int>(i));
    ack->set_ok(status.ok());
    if (!status.ok()) {
      std::string error(status.message());
      if (v.kind == CommitVerdict::Kind::kParked) {
        error = absl::StrCat(
            "the coordinator's store cannot write; it keeps the results and "
            "commits them when it can: ",
            error);
      } else if (v.kind == CommitVerdict::Kind::kRetry || v.kind == CommitVerdict::Kind::kFailed) {
        absl::StrAppend(&error, " (attempt ", v.attempts, " of ",
                        c_->options_.scheduler.max_attempts, ")");
      }
      ack->set_error(error);
    }
    verdicts.push_back(std::move(v));
  }
  {
    std::lock_guard<std::mutex> lock(c_->mu_);
    if (c_->scheduler_.degraded()) {
      ToProto(*c_->scheduler_.degraded(), *c_->clock_, resp->mutable_degraded());
    }
  }
  c_->Settle(verdicts);
  return grpc::Status::OK;
}

grpc::Status Coordinator::WorkerService::FailRun(grpc::ServerContext* ctx,
                                                 const v1::FailRunRequest* req,
                                                 v1::FailRunResponse* resp) {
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
  std::vector<CommitVerdict> verdicts;
  for (int i = 0; i < req->runs_size(); ++i) {
    if (!begun[static_cast<size_t>(i)]) continue;
    const absl::Status status = pending[static_cast<size_t>(i)].get();
    {
      std::lock_guard<std::mutex> lock(c_->mu_);
      verdicts.push_back(c_->scheduler_.FinishFail(
          req->runs(i).run_id(), status, absl::StrCat("worker: ", req->runs(i).reason())));
    }
    resp->mutable_acks(i)->set_ok(status.ok());
    if (!status.ok()) resp->mutable_acks(i)->set_error(std::string(status.message()));
  }
  c_->Settle(verdicts);
  return grpc::Status::OK;
}

grpc::Status Coordinator::WorkerService::Heartbeat(grpc::ServerContext* ctx,
                                                   const v1::HeartbeatRequest* req,
                                                   v1::HeartbeatResponse* resp) {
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

grpc::Status Coordinator::WorkerService::CheckWorker(const grpc::ServerContext& ctx,
                                                     const std::string& worker_id) {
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

}  // namespace mmrl::farm
