// The coordinator's client service: submit a sweep (or its dry run), status,
// list, cancel, resume, retry.
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/config.h"
#include "runner/sweep.h"
#include "server/farm/auth.h"
#include "server/farm/coordinator_services.h"
#include "server/store/sweep_plan.h"

namespace mmrl::farm {
namespace {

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

// The runs the coordinator holds queued: pending or leased, over all sweeps.
// The caller holds the coordinator's mu_.
int64_t QueuedRuns(const Scheduler& scheduler) {
  int64_t queued = 0;
  for (const SweepProgress& p : scheduler.Progress()) queued += p.pending + p.running;
  return queued;
}

}  // namespace

grpc::Status Coordinator::ClientService::SubmitSweep(grpc::ServerContext* ctx,
                                                     const v1::SubmitSweepRequest* req,
                                                     v1::SubmitSweepResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  // At most max_concurrent_submits calls parse and expand at once (each may
  // hold a 1 MiB text and its expansion); the next is refused now, not queued.
  Admission::Ticket ticket = c_->submit_admission_.TryEnter();
  if (!ticket) {
    return grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat(c_->submit_admission_.limit(),
                     " submission(s) in progress (--max-concurrent-submits); retry"));
  }
  if (req->sweep_json().size() > kMaxSweepJsonBytes) {
    return Invalid(absl::StrCat("sweep_json has ", req->sweep_json().size(),
                                " bytes; the limit is ", kMaxSweepJsonBytes));
  }
  absl::StatusOr<v1::Sweep> sweep =
      runner::ParseSweepJson(req->sweep_json(), c_->options_.max_json_depth);
  if (!sweep.ok()) return Invalid(std::string(sweep.status().message()));
  // A new sweep must fit beside the runs already queued: checked from its
  // count before it is expanded, and again (authoritative: every sweep is
  // added under submit_mu_) before it is recorded. A resubmission adds nothing.
  const uint64_t count = runner::CountSweepRuns(*sweep);
  auto over_queue = [&]() -> std::optional<grpc::Status> {
    std::lock_guard<std::mutex> lock(c_->mu_);
    // A sweep held already adds at most the runs it does not hold (it grew).
    const std::optional<int64_t> held = c_->scheduler_.SweepId(sweep->name());
    const std::optional<SweepProgress> progress =
        held ? c_->scheduler_.Progress(*held) : std::nullopt;
    const uint64_t have = progress ? static_cast<uint64_t>(progress->total) : 0;
    const uint64_t adds = count > have ? count - have : 0;
    if (adds == 0) return std::nullopt;
    // Too large by itself: Expand refuses it (INVALID_ARGUMENT), retrying cannot help.
    if (count > c_->options_.max_runs_per_sweep) return std::nullopt;
    const int64_t queued = QueuedRuns(c_->scheduler_);
    if (static_cast<uint64_t>(queued) + adds <= c_->options_.max_queued_runs) return std::nullopt;
    return grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat("the coordinator holds ", queued, " pending or running runs; this sweep's ",
                     adds, " would pass the limit of ", c_->options_.max_queued_runs,
                     " (--max-queued-runs): wait for sweeps to finish, or cancel one"));
  };
  // A dry run queues nothing: no queue bound applies.
  const bool dry_run = req->dry_run();
  if (!dry_run) {
    if (std::optional<grpc::Status> refused = over_queue()) return *refused;
  }
  absl::StatusOr<store::SweepPlan> plan =
      store::SweepPlan::Expand(*sweep, c_->options_.max_runs_per_sweep);
  if (!plan.ok()) return Invalid(std::string(plan.status().message()));

  std::lock_guard<std::mutex> submit_lock(c_->submit_mu_);
  if (!dry_run) {
    if (std::optional<grpc::Status> refused = over_queue()) return *refused;
  }
  // Adaptive studies keep the seeds the stored sweep has planned.
  absl::StatusOr<v1::Sweep> resubmitted;
  absl::Status status = c_->writer_
                            ->Submit([&](store::ResultsStore& s) -> absl::Status {
                              resubmitted = store::WithStoredPlannedSeeds(s, *sweep);
                              return resubmitted.status();
                            })
                            .get();
  if (!status.ok()) return ToGrpc(status);
  if (!google::protobuf::util::MessageDifferencer::Equals(*resubmitted, *sweep)) {
    plan = store::SweepPlan::Expand(*resubmitted, c_->options_.max_runs_per_sweep);
    if (!plan.ok()) return Invalid(std::string(plan.status().message()));
  }
  if (dry_run) return DryRun(*plan, resp);
  bool created = false;
  absl::StatusOr<store::RecordedPlan> recorded = c_->RecordAndQueue(*plan, &created);
  if (!recorded.ok()) return ToGrpc(recorded.status());
  c_->WakeIfDecisionDue({recorded->sweep_id});  // resubmitted, its runs all done: decided now
  const int64_t sweep_id = recorded->sweep_id;
  const std::vector<store::RunRow>& rows = recorded->rows;
  resp->set_sweep_id(sweep_id);
  resp->set_name(plan->name());
  resp->set_runs(static_cast<int64_t>(rows.size()));
  resp->set_created(created);
  return grpc::Status::OK;
}

absl::StatusOr<store::RecordedPlan> Coordinator::RecordAndQueue(const store::SweepPlan& plan,
                                                                bool* created) {
  absl::StatusOr<store::RecordedPlan> recorded;
  std::optional<ProcessProvenance> bound;  // the build of its first run, if one ran
  absl::Status status = writer_
                            ->Submit([&](store::ResultsStore& s) -> absl::Status {
                              recorded = store::RecordPlan(s, plan);
                              if (!recorded.ok()) return recorded.status();
                              absl::StatusOr<std::optional<ProcessProvenance>> b =
                                  s.SweepBinding(recorded->sweep_id);
                              if (!b.ok()) return b.status();
                              bound = std::move(*b);
                              return absl::OkStatus();
                            })
                            .get();
  if (!status.ok()) return status;
  *created = false;
  std::lock_guard<std::mutex> lock(mu_);
  const bool held = scheduler_.HasSweep(plan.name());
  if (!held || recorded->added > 0) {  // new, or grown: the scheduler takes what it lacks
    std::vector<v1::RunSpec> specs;
    specs.reserve(recorded->rows.size());
    for (size_t i : recorded->plan_index) {
      // A done run needs no spec (as for the runs Coordinator::Load reads).
      specs.push_back(i == store::RecordedPlan::kNotPlanned ? v1::RunSpec() : plan.runs()[i].spec);
    }
    scheduler_.AddSweep({recorded->sweep_id, plan.name(), plan.spec_json()}, recorded->rows,
                        std::move(specs));
    if (bound && !held) scheduler_.BindSweep(recorded->sweep_id, *bound);
    *created = !held;
  }
  TrackClaims(recorded->sweep_id, plan.spec_json());
  return recorded;
}

grpc::Status Coordinator::ClientService::DryRun(const store::SweepPlan& plan,
                                                v1::SubmitSweepResponse* resp) {
  std::optional<std::pair<int64_t, std::string>> stored;
  std::vector<std::pair<std::string, std::string>> runs;  // (run key, status)
  std::unordered_map<std::string, std::string> held;      // config -> status, stored runs
  // A read on the writer's connection: the op writes nothing, so its
  // transaction commits empty.
  absl::Status status = c_->writer_
                            ->Submit([&](store::ResultsStore& s) -> absl::Status {
                              MMRL_ASSIGN_OR_RETURN(stored, s.FindSweep(plan.name()));
                              std::unordered_set<std::string> keys;  // the sweep's stored run keys
                              if (stored) {
                                MMRL_ASSIGN_OR_RETURN(const std::vector<store::RunRow> rows,
                                                      s.ListRuns(stored->first));
                                for (const store::RunRow& row : rows) {
                                  runs.emplace_back(row.plan.run_key, row.status);
                                  keys.insert(row.plan.run_key);
                                }
                              }
                              // Which of the runs it would add the store holds (by identity):
                              // those are linked, not run again.
                              for (const store::PlannedRun& run : plan.planned()) {
                                if (keys.count(run.run_key) > 0) continue;
                                MMRL_ASSIGN_OR_RETURN(const auto found, s.FindRun(run.config_json));
                                if (found) held.emplace(run.config_json, found->second);
                              }
                              return absl::OkStatus();
                            })
                            .get();
  if (!status.ok()) return ToGrpc(status);
  const store::PlanDiff diff =
      store::DiffPlan(plan, stored ? std::make_optional(stored->second) : std::nullopt, runs,
                      [&](const std::string& config) -> std::optional<std::string> {
                        auto it = held.find(config);
                        if (it == held.end()) return std::nullopt;
                        return it->second;
                      });
  if (!diff.refused.empty()) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, diff.refused);
  }
  resp->set_sweep_id(stored ? stored->first : 0);
  resp->set_name(plan.name());
  resp->set_runs(static_cast<int64_t>(runs.size()) + diff.runs_added());
  resp->set_created(false);
  resp->set_plan_text(store::FormatPlanDiff(plan, diff));
  resp->set_runs_added(diff.runs_added());
  resp->set_runs_kept(static_cast<int64_t>(runs.size()));
  return grpc::Status::OK;
}

grpc::Status Coordinator::ClientService::Requeue(const std::string& name,
                                                 store::ResultsStore::Requeue which,
                                                 bool failed_only, v1::RequeueResponse* resp) {
  if (name.empty() || name.size() > kMaxNameBytes) {
    return Invalid("a sweep name of 1..128 bytes is required");
  }
  // Serialised with submissions: the store's rows and the scheduler's runs
  // change together.
  std::lock_guard<std::mutex> submit_lock(c_->submit_mu_);
  {
    std::lock_guard<std::mutex> lock(c_->mu_);
    if (!c_->scheduler_.SweepId(name)) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND, absl::StrCat("no sweep named '", name, "'"));
    }
  }
  absl::StatusOr<std::vector<store::RunRow>> rows;
  absl::Status status = c_->writer_
                            ->Submit([&](store::ResultsStore& s) -> absl::Status {
                              rows = s.RequeueRuns(name, which, failed_only);
                              return rows.status();
                            })
                            .get();
  if (!status.ok()) return ToGrpc(status);
  std::vector<v1::RunSpec> specs;
  specs.reserve(rows->size());
  for (const store::RunRow& row : *rows) {
    absl::StatusOr<v1::RunSpec> spec = runner::FromJson(row.plan.config_json);
    if (!spec.ok()) {
      return grpc::Status(grpc::StatusCode::DATA_LOSS,
                          absl::StrCat("run ", row.run_id, ": stored config does not parse: ",
                                       spec.status().message()));
    }
    specs.push_back(std::move(*spec));
  }
  std::lock_guard<std::mutex> lock(c_->mu_);
  resp->set_runs_queued(c_->scheduler_.Requeue(*rows, std::move(specs)));
  if (std::optional<int64_t> id = c_->scheduler_.SweepId(name)) {
    resp->set_runs_done(c_->scheduler_.Progress(*id)->done);
  }
  return grpc::Status::OK;
}

grpc::Status Coordinator::ClientService::ResumeSweep(grpc::ServerContext* ctx,
                                                     const v1::ResumeSweepRequest* req,
                                                     v1::RequeueResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  return Requeue(req->name(), store::ResultsStore::Requeue::kResume, false, resp);
}

grpc::Status Coordinator::ClientService::RetrySweep(grpc::ServerContext* ctx,
                                                    const v1::RetrySweepRequest* req,
                                                    v1::RequeueResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  return Requeue(req->name(), store::ResultsStore::Requeue::kRetry, req->failed_only(), resp);
}

grpc::Status Coordinator::ClientService::GetStatus(grpc::ServerContext* ctx,
                                                   const v1::GetStatusRequest* req,
                                                   v1::GetStatusResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  if (req->name().size() > kMaxNameBytes) return Invalid("sweep name too long");
  std::lock_guard<std::mutex> lock(c_->mu_);
  auto add = [&](const SweepProgress& p) {
    v1::SweepStatus* out = resp->add_sweeps();
    ToProto(p, out);
    out->set_deciding(c_->AwaitsDecision(p.sweep_id));
    if (auto it = c_->claims_.find(p.sweep_id); it != c_->claims_.end()) {
      for (const v1::ClaimState& claim : it->second.claims) *out->add_claims() = claim;
    }
  };
  if (req->name().empty()) {
    for (const SweepProgress& p : c_->scheduler_.Progress()) add(p);
  } else {
    std::optional<int64_t> id = c_->scheduler_.SweepId(req->name());
    if (!id) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND,
                          absl::StrCat("no sweep named '", req->name(), "'"));
    }
    add(*c_->scheduler_.Progress(*id));
  }
  resp->set_workers(c_->scheduler_.LiveWorkers());
  resp->set_uptime_s(static_cast<double>(c_->clock_->NowMs() - c_->started_ms_) / 1000.0);
  if (c_->scheduler_.degraded()) {
    ToProto(*c_->scheduler_.degraded(), *c_->clock_, resp->mutable_degraded());
  }
  return grpc::Status::OK;
}

grpc::Status Coordinator::ClientService::ListSweeps(grpc::ServerContext* ctx,
                                                    const v1::ListSweepsRequest*,
                                                    v1::ListSweepsResponse* resp) {
  if (absl::Status s = CheckToken(*ctx, c_->options_.token); !s.ok()) return ToGrpc(s);
  std::lock_guard<std::mutex> lock(c_->mu_);
  for (const SweepProgress& p : c_->scheduler_.Progress()) ToProto(p, resp->add_sweeps());
  return grpc::Status::OK;
}

grpc::Status Coordinator::ClientService::CancelSweep(grpc::ServerContext* ctx,
                                                     const v1::CancelSweepRequest* req,
                                                     v1::CancelSweepResponse* resp) {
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

}  // namespace mmrl::farm
