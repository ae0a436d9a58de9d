#include "server/farm/scheduler.h"

#include <algorithm>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "runner/provenance.h"
#include "runner/recording.h"
#include "server/store/sqlite.h"

namespace mmrl::farm {

// A run recorded as epochs streams them all in one message with its last
// trial (runner/recording.h); planning keeps them within this.
static_assert(kMaxTrialsPerMessage >= runner::kMaxEpochRowsPerRun);

Scheduler::Scheduler(const Clock* clock, SchedulerOptions options)
    : clock_(clock), options_(options) {
  std::random_device rd;
  incarnation_ = absl::StrFormat("%08x", rd());
}

void Scheduler::AddSweep(const store::SweepRow& sweep, const std::vector<store::RunRow>& rows,
                         std::vector<v1::RunSpec> specs) {
  SweepState& s = sweeps_[sweep.sweep_id];
  s.name = sweep.name;
  sweep_by_name_[sweep.name] = sweep.sweep_id;
  for (size_t i = 0; i < rows.size(); ++i) {
    const store::RunRow& row = rows[i];
    if (auto held = runs_.find(row.run_id); held != runs_.end()) {
      // Held already: a sweep that grew, or a run another sweep planned too
      // (one run per configuration and seed): it keeps its state, and counts
      // in this sweep's progress once.
      std::vector<int64_t>& in = held->second.sweeps;
      if (std::find(in.begin(), in.end(), sweep.sweep_id) == in.end()) {
        in.push_back(sweep.sweep_id);
        s.run_ids.push_back(row.run_id);
      }
      continue;
    }
    RunState& r = runs_[row.run_id];
    r.sweeps.push_back(sweep.sweep_id);
    r.run_key = row.plan.run_key;
    r.trials = row.plan.trials;
    r.epoch = row.lease_epoch;
    r.attempts = row.attempts;
    r.error = row.error;
    if (row.status == "done") {
      r.phase = RunPhase::kDone;
    } else if (row.status == "failed") {
      r.phase = RunPhase::kFailed;
    } else if (row.status == "cancelled") {
      r.phase = RunPhase::kCancelled;
    } else {
      r.phase = RunPhase::kPending;
      if (i < specs.size()) r.spec = std::move(specs[i]);
      queue_.push_back(row.run_id);
    }
    s.run_ids.push_back(row.run_id);
  }
}

bool Scheduler::HasSweep(const std::string& name) const { return sweep_by_name_.count(name) > 0; }

std::optional<int64_t> Scheduler::SweepId(const std::string& name) const {
  auto it = sweep_by_name_.find(name);
  if (it == sweep_by_name_.end()) return std::nullopt;
  return it->second;
}

std::string Scheduler::RegisterWorker(const std::string& name, int threads,
                                      std::shared_ptr<const ProcessProvenance> build) {
  const std::string id = absl::StrCat("w", next_worker_++, ".", incarnation_);
  WorkerState& w = workers_[id];
  w.name = name;
  w.last_seen_ms = clock_->NowMs();
  w.threads = std::max(threads, 1);
  w.build = std::move(build);
  return id;
}

RunProvenance Scheduler::WorkerProvenance(const std::string& worker_id) const {
  RunProvenance p;
  const auto it = workers_.find(worker_id);
  if (it == workers_.end()) return p;
  p.process = it->second.build;
  p.threads = it->second.threads;
  return p;
}

bool Scheduler::KnowsWorker(const std::string& worker_id) const {
  return workers_.count(worker_id) > 0;
}

int Scheduler::CapOf(const WorkerState& w) const {
  const int64_t per_threads =
      static_cast<int64_t>(std::max(w.threads, 1)) * std::max(options_.leases_per_thread, 1);
  return static_cast<int>(std::min<int64_t>(per_threads, options_.max_leases_per_worker));
}

int Scheduler::LeaseCap(const std::string& worker_id) const {
  auto it = workers_.find(worker_id);
  return it == workers_.end() ? 0 : CapOf(it->second);
}

int Scheduler::LeasesHeld(const std::string& worker_id) const {
  auto it = workers_.find(worker_id);
  return it == workers_.end() ? 0 : it->second.held;
}

void Scheduler::Release(RunState& r) {
  if (!r.worker_id.empty()) {
    auto it = workers_.find(r.worker_id);
    if (it != workers_.end()) {
      --it->second.held;
      it->second.bytes -= r.bytes;
    }
    r.worker_id.clear();
  }
  r.bytes = 0;
  r.buffer.clear();
  r.epochs.clear();
  r.snapshots.clear();
  r.snapshot_keys.clear();
  r.rules.reset();
  r.names.reset();  // after the buffer, whose names point into it
}

int64_t Scheduler::LiveWorkers() const {
  const int64_t now = clock_->NowMs();
  int64_t n = 0;
  for (const auto& [id, w] : workers_) n += now - w.last_seen_ms <= options_.lease_ms ? 1 : 0;
  return n;
}

void Scheduler::Touch(const std::string& worker_id) {
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.last_seen_ms = clock_->NowMs();
}

void Scheduler::BindSweep(int64_t sweep_id, const ProcessProvenance& first) {
  auto it = sweeps_.find(sweep_id);
  if (it == sweeps_.end() || first.fingerprint.empty()) return;
  it->second.fingerprint = first.fingerprint;
  it->second.bound_build = runner::BuildText(&first);
}

std::string Scheduler::SweepFingerprint(int64_t sweep_id) const {
  auto it = sweeps_.find(sweep_id);
  return it == sweeps_.end() ? "" : it->second.fingerprint;
}

std::string Scheduler::Fence(const std::string& sweep, const ProcessProvenance* build,
                             const std::string& who) const {
  const auto id = sweep_by_name_.find(sweep);
  if (id == sweep_by_name_.end()) return "";
  const SweepState& s = sweeps_.at(id->second);
  return runner::FenceRefusal(s.name, s.fingerprint, s.bound_build, build, who);
}

std::vector<LeaseGrant> Scheduler::Lease(const std::string& worker_id, int max_runs,
                                         std::string* refused) {
  std::vector<LeaseGrant> grants;
  auto w = workers_.find(worker_id);
  if (w == workers_.end()) return grants;
  w->second.last_seen_ms = clock_->NowMs();
  if (degraded_) return grants;  // nothing new until the store can write again
  const int room = std::min(max_runs, CapOf(w->second) - w->second.held);
  const int64_t expires = clock_->NowMs() + options_.lease_ms;
  const ProcessProvenance* build = w->second.build.get();
  const std::string fingerprint = build != nullptr ? build->fingerprint : "";
  std::vector<int64_t> fenced;  // runs of sweeps bound to another fingerprint, in queue order
  std::string why;
  while (static_cast<int>(grants.size()) < room && !queue_.empty()) {
    const int64_t run_id = queue_.front();
    queue_.pop_front();
    auto it = runs_.find(run_id);
    if (it == runs_.end() || it->second.phase != RunPhase::kPending) continue;  // stale entry
    RunState& r = it->second;
    SweepState& sweep = sweeps_[r.sweeps.front()];  // the fence of its first sweep
    if (sweep.fingerprint.empty() && !fingerprint.empty()) {
      sweep.fingerprint = fingerprint;  // its first executed run: the sweep's numerics
      sweep.bound_build = runner::BuildText(build);
    }
    if (sweep.fingerprint != fingerprint) {
      fenced.push_back(run_id);
      if (why.empty()) {
        why = runner::FenceRefusal(sweep.name, sweep.fingerprint, sweep.bound_build, build,
                                   "this worker");
      }
      continue;
    }
    r.phase = RunPhase::kLeased;
    r.epoch += 1;
    r.worker_id = worker_id;
    r.expires_ms = expires;
    r.buffer.clear();
    r.epochs.clear();
    r.snapshots.clear();
    r.snapshot_keys.clear();
    r.bytes = 0;
    r.rules.reset();
    r.names.reset();
    ++w->second.held;
    grants.push_back({run_id, r.epoch, r.run_key, &r.spec});
  }
  queue_.insert(queue_.begin(), fenced.begin(), fenced.end());
  if (refused != nullptr && grants.empty()) *refused = why;
  return grants;
}

void Scheduler::UndoLease(const std::vector<LeaseGrant>& grants) {
  for (auto g = grants.rbegin(); g != grants.rend(); ++g) {
    auto it = runs_.find(g->run_id);
    if (it == runs_.end() || it->second.phase != RunPhase::kLeased ||
        it->second.epoch != g->epoch) {
      continue;
    }
    // The epoch stays incremented: it may have reached the database.
    it->second.phase = RunPhase::kPending;
    Release(it->second);
    queue_.push_front(g->run_id);
  }
}

absl::Status Scheduler::CheckLease(const std::string& worker_id, int64_t run_id,
                                   int64_t epoch) const {
  auto it = runs_.find(run_id);
  if (it == runs_.end()) return absl::NotFoundError(absl::StrCat("run ", run_id, " is unknown"));
  const RunState& r = it->second;
  if (r.phase != RunPhase::kLeased) {
    return absl::FailedPreconditionError(
        absl::StrCat("run ", run_id, " is not leased (stale attempt, epoch ", epoch, ")"));
  }
  if (r.epoch != epoch || r.worker_id != worker_id) {
    return absl::FailedPreconditionError(absl::StrCat(
        "run ", run_id, ": epoch ", epoch, " is stale (current lease epoch ", r.epoch, ")"));
  }
  if (r.expires_ms <= clock_->NowMs()) {
    return absl::FailedPreconditionError(
        absl::StrCat("run ", run_id, ": lease epoch ", epoch, " has expired"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<NameTable>> Scheduler::LeaseNames(const std::string& worker_id,
                                                                 int64_t run_id, int64_t epoch) {
  if (absl::Status s = CheckLease(worker_id, run_id, epoch); !s.ok()) return s;
  RunState& r = runs_.at(run_id);
  if (!r.names) r.names = std::make_shared<NameTable>();
  return r.names;
}

absl::Status Scheduler::CheckBudgets(int64_t run_id, int64_t run_bytes,
                                     int64_t worker_bytes) const {
  if (run_bytes > options_.max_run_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("run ", run_id, ": buffering this message would hold ", run_bytes,
                     " bytes for the run, over its budget of ", options_.max_run_bytes,
                     " (mmrl-coordinator --max-run-bytes)"));
  }
  if (worker_bytes > options_.max_worker_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "run ", run_id, ": buffering this message would hold ", worker_bytes,
        " bytes for the worker's leases, over its budget of ", options_.max_worker_bytes,
        " (mmrl-coordinator --max-worker-bytes); complete the runs streamed so far first"));
  }
  return absl::OkStatus();
}

absl::Status Scheduler::CheckRoom(const std::string& worker_id,
                                  const std::vector<Room>& entries) const {
  auto w = workers_.find(worker_id);
  if (w == workers_.end()) return absl::OkStatus();  // CheckLease refuses it
  int64_t worker_bytes = w->second.bytes;
  std::map<int64_t, int64_t> run_bytes;
  for (const Room& e : entries) {
    auto r = runs_.find(e.run_id);
    if (r == runs_.end()) continue;
    auto [it, fresh] = run_bytes.try_emplace(e.run_id, r->second.bytes);
    if (e.restarts) {
      worker_bytes -= it->second;
      it->second = 0;
    }
    it->second += e.bytes;
    worker_bytes += e.bytes;
    if (absl::Status s = CheckBudgets(e.run_id, it->second, worker_bytes); !s.ok()) return s;
  }
  return absl::OkStatus();
}

absl::Status Scheduler::AppendMetrics(const std::string& worker_id, int64_t run_id, int64_t epoch,
                                      std::vector<TrialMetrics> trials,
                                      std::vector<ModuleSnapshot> snapshots) {
  std::vector<MetricsAppend> entries(1);
  entries[0].run_id = run_id;
  entries[0].epoch = epoch;
  entries[0].trials = std::move(trials);
  entries[0].snapshots = std::move(snapshots);
  if (absl::Status s = AppendBatch(worker_id, entries); !s.ok()) return s;
  return entries[0].lease;
}

absl::StatusOr<std::shared_ptr<const runner::MetricsRules>> Scheduler::RulesOf(
    const v1::RunSpec& spec) {
  // The rules do not depend on the seed: the runs of one configuration share them.
  v1::RunSpec key_spec = spec;
  key_spec.clear_seed();
  std::string key = key_spec.SerializeAsString();
  if (auto it = rules_cache_.find(key); it != rules_cache_.end()) return it->second;
  absl::StatusOr<runner::MetricsRules> rules = runner::MetricsRulesOf(spec);
  if (!rules.ok()) return rules.status();
  if (rules_cache_.size() >= kMaxCachedRules) rules_cache_.clear();  // bounded, rebuilt on demand
  auto shared = std::make_shared<const runner::MetricsRules>(std::move(*rules));
  rules_cache_.emplace(std::move(key), shared);
  return shared;
}

absl::Status Scheduler::AppendBatch(const std::string& worker_id,
                                    std::vector<MetricsAppend>& entries) {
  // First every check, on what the runs would hold after each entry (several
  // entries may be of one run); then, only if all pass, the appends.
  struct After {
    int64_t trials = 0;  // buffered
    int64_t bytes = 0;
    bool restarted = false;  // the buffered snapshots are dropped
    std::set<std::tuple<int, int, std::string>> added;
  };
  std::map<int64_t, After> after;
  std::vector<int64_t> bytes(entries.size(), 0);
  auto w = workers_.find(worker_id);
  int64_t worker_bytes = w == workers_.end() ? 0 : w->second.bytes;
  for (size_t i = 0; i < entries.size(); ++i) {
    MetricsAppend& e = entries[i];
    e.lease = CheckLease(worker_id, e.run_id, e.epoch);
    if (!e.lease.ok()) continue;
    RunState& r = runs_.at(e.run_id);
    if (!r.rules) {
      absl::StatusOr<std::shared_ptr<const runner::MetricsRules>> rules = RulesOf(r.spec);
      if (!rules.ok()) {
        return absl::InternalError(absl::StrCat("run ", e.run_id, ": its spec gives no rules for ",
                                                "its metrics: ", rules.status().message()));
      }
      r.rules = std::move(*rules);
    }
    auto [a, fresh] = after.try_emplace(e.run_id);
    if (fresh) {
      a->second.trials = static_cast<int64_t>(r.buffer.size());
      a->second.bytes = r.bytes;
    }
    After& now = a->second;
    const bool epochs = !runner::KeepsTrialRows(r.rules->recording);
    if (!epochs && !e.epochs.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "run ", e.run_id, " keeps its trials rows (recording.trials ALL); got epochs"));
    }
    if (epochs && !e.trials.empty()) {
      // A run recorded as epochs streams its last trial alone, with its
      // epochs: all of the run's trials at once (a resend starts it over).
      if (e.trials.size() != 1 || e.trials.front().trial != r.trials || e.epochs.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "run ", e.run_id, " is recorded as epochs: it streams its last trial (", r.trials,
            ") alone with its epochs; got ", e.trials.size(), " trials from ",
            e.trials.front().trial, " and ", e.epochs.size(), " epochs"));
      }
      if (absl::Status s = runner::CheckTrial(*r.rules, e.trials.front()); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, ": ", s.message()));
      }
      if (absl::Status s = runner::CheckEpochs(*r.rules, e.epochs); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, ": ", s.message()));
      }
      worker_bytes -= now.bytes;
      now = After{r.trials, 0, true, {}};
    } else if (epochs && !e.epochs.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("run ", e.run_id, ": epochs come with the run's last trial"));
    } else if (!e.trials.empty()) {
      const int first = e.trials.front().trial;
      if (first == 1) {  // a resent stream starts the run over
        worker_bytes -= now.bytes;
        now = After{0, 0, true, {}};
      } else if (first != now.trials + 1) {
        return absl::InvalidArgumentError(absl::StrCat(
            "run ", e.run_id, ": trials start at ", first, " but ", now.trials, " are buffered"));
      }
      if (static_cast<int64_t>(first - 1) + static_cast<int64_t>(e.trials.size()) > r.trials) {
        return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, " has ", r.trials,
                                                       " trials; got trials up to ",
                                                       first - 1 + e.trials.size()));
      }
      for (size_t k = 0; k < e.trials.size(); ++k) {
        const TrialMetrics& t = e.trials[k];
        if (t.trial != first + static_cast<int>(k)) {
          return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, ": trial ", t.trial,
                                                         " where ", first + k, " was due"));
        }
        if (absl::Status s = runner::CheckTrial(*r.rules, t); !s.ok()) {
          return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, ": ", s.message()));
        }
      }
      now.trials = first - 1 + static_cast<int64_t>(e.trials.size());
    }
    for (const ModuleSnapshot& snap : e.snapshots) {
      if (absl::Status s = runner::CheckSnapshot(*r.rules, snap); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("run ", e.run_id, ": ", s.message()));
      }
      std::tuple<int, int, std::string> key{snap.trial, snap.module, snap.kind};
      if ((!now.restarted && r.snapshot_keys.count(key) > 0) || !now.added.insert(key).second) {
        return absl::InvalidArgumentError(
            absl::StrCat("run ", e.run_id, ": snapshot (trial ", snap.trial, ", module ",
                         snap.module, ", kind '", snap.kind, "') was already streamed"));
      }
    }
    bytes[i] = BufferedBytes(e.trials, e.snapshots, e.epochs);
    now.bytes += bytes[i];
    worker_bytes += bytes[i];
    if (absl::Status s = CheckBudgets(e.run_id, now.bytes, worker_bytes); !s.ok()) return s;
  }
  for (size_t i = 0; i < entries.size(); ++i) {
    MetricsAppend& e = entries[i];
    if (!e.lease.ok()) continue;
    RunState& r = runs_.at(e.run_id);
    WorkerState& ws = workers_.at(worker_id);
    if (!e.trials.empty() && (e.trials.front().trial == 1 || !e.epochs.empty())) {
      r.buffer.clear();
      r.epochs.clear();
      r.snapshots.clear();
      r.snapshot_keys.clear();
      ws.bytes -= r.bytes;
      r.bytes = 0;
    }
    r.bytes += bytes[i];
    ws.bytes += bytes[i];
    for (const ModuleSnapshot& snap : e.snapshots) {
      r.snapshot_keys.emplace(snap.trial, snap.module, snap.kind);
    }
    if (r.buffer.empty()) {
      // The first message of a run: take its vector, and make room for the
      // rest once: the run's trials (the sweep's count bounds the buffer),
      // but no more rows than its byte budget could hold (a first message
      // must not make the coordinator reserve rows nobody sends: 10^7 trials
      // would be 2.5 GB), and none for a run recorded as epochs (it sends
      // its last trial alone).
      r.buffer = std::move(e.trials);
      const size_t room =
          runner::KeepsTrialRows(r.rules->recording)
              ? std::min(static_cast<size_t>(r.trials),
                         static_cast<size_t>(options_.max_run_bytes) / sizeof(TrialMetrics))
              : 0;
      if (r.buffer.size() < room) r.buffer.reserve(room);
    } else {
      r.buffer.insert(r.buffer.end(), std::make_move_iterator(e.trials.begin()),
                      std::make_move_iterator(e.trials.end()));
    }
    r.snapshots.insert(r.snapshots.end(), std::make_move_iterator(e.snapshots.begin()),
                       std::make_move_iterator(e.snapshots.end()));
    if (!e.epochs.empty()) r.epochs = std::move(e.epochs);
  }
  return absl::OkStatus();
}

int64_t Scheduler::BufferedBytesOf(int64_t run_id) const {
  auto it = runs_.find(run_id);
  return it == runs_.end() ? 0 : it->second.bytes;
}

int64_t Scheduler::WorkerBufferedBytes(const std::string& worker_id) const {
  auto it = workers_.find(worker_id);
  return it == workers_.end() ? 0 : it->second.bytes;
}

absl::StatusOr<RunResult> Scheduler::BeginCommit(const std::string& worker_id, int64_t run_id,
                                                 int64_t epoch,
                                                 std::shared_ptr<const NameTable>* names) {
  Touch(worker_id);
  if (absl::Status s = CheckLease(worker_id, run_id, epoch); !s.ok()) return s;
  RunState& r = runs_.at(run_id);
  if (!r.epochs.empty()) {
    // A run recorded as epochs: its epochs and its last trial (AppendBatch
    // checked them together).
    if (r.buffer.size() != 1 || r.buffer.front().trial != r.trials) {
      return absl::FailedPreconditionError(absl::StrCat(
          "run ", run_id, " is recorded as epochs but its last trial was not streamed"));
    }
  } else if (static_cast<int>(r.buffer.size()) != r.trials) {
    return absl::FailedPreconditionError(absl::StrCat(
        "run ", run_id, " has ", r.trials, " trials but ", r.buffer.size(), " were streamed"));
  }
  RunResult result;
  result.run_id = run_id;
  result.trials = std::move(r.buffer);
  result.snapshots = std::move(r.snapshots);
  result.epochs = std::move(r.epochs);
  r.epochs.clear();
  r.buffer.clear();
  r.snapshots.clear();
  r.phase = RunPhase::kCommitting;
  if (names != nullptr) *names = r.names;
  return result;
}

CommitVerdict Scheduler::VerdictFor(int64_t run_id, const RunState& r) {
  CommitVerdict v;
  v.run_id = run_id;
  v.run_key = r.run_key;
  v.epoch = r.epoch;
  return v;
}

CommitVerdict Scheduler::FinishCommit(int64_t run_id, const absl::Status& status,
                                      std::shared_ptr<const RunResult> result,
                                      std::shared_ptr<const NameTable> names) {
  auto it = runs_.find(run_id);
  if (it == runs_.end() || it->second.phase != RunPhase::kCommitting) return {};
  RunState& r = it->second;
  parked_.erase(run_id);  // a retried parked commit ends here, one way or another
  if (!status.ok()) return WriteFailed(run_id, r, status, std::move(result), std::move(names));
  CommitVerdict v = VerdictFor(run_id, r);
  v.kind = CommitVerdict::Kind::kDone;
  Release(r);
  r.phase = RunPhase::kDone;
  r.spec.Clear();
  if (const std::optional<int64_t> lasted = LeaveDegraded()) {
    v.left_degraded = true;
    v.degraded_ms = *lasted;
  }
  return v;
}

CommitVerdict Scheduler::WriteFailed(int64_t run_id, RunState& r, const absl::Status& status,
                                     std::shared_ptr<const RunResult> result,
                                     std::shared_ptr<const NameTable> names) {
  CommitVerdict v = VerdictFor(run_id, r);
  v.cause = std::string(status.message());
  if (!r.worker_id.empty()) {
    auto w = workers_.find(r.worker_id);
    v.worker =
        w == workers_.end() ? r.worker_id : absl::StrCat(r.worker_id, " (", w->second.name, ")");
  }
  Release(r);
  switch (store::ClassifyWriteFailure(status)) {
    case store::WriteFailure::kStore:
      v.entered_degraded = EnterDegraded(v.cause);
      if (result) {
        v.kind = CommitVerdict::Kind::kParked;  // still 'committing': it cannot expire
        parked_[run_id] = {run_id, std::move(result), std::move(names)};
        return v;
      }
      break;
    case store::WriteFailure::kData:
      v.attempts = ++r.attempts;
      if (r.attempts >= options_.max_attempts) {
        v.kind = CommitVerdict::Kind::kFailed;
        r.phase = RunPhase::kFailed;
        r.error = absl::StrCat("commit failed (attempt ", r.attempts, " of max_attempts ",
                               options_.max_attempts, "; last from worker ", v.worker, ", epoch ",
                               r.epoch, "): ", v.cause);
        v.error = r.error;
        return v;
      }
      v.kind = CommitVerdict::Kind::kRetry;
      r.phase = RunPhase::kPending;
      queue_.push_back(run_id);  // behind the others: a bad run does not take the head
      return v;
    case store::WriteFailure::kNone:
    case store::WriteFailure::kNotRun:
      break;
  }
  v.kind = CommitVerdict::Kind::kRequeued;
  r.phase = RunPhase::kPending;
  queue_.push_front(run_id);
  return v;
}

absl::Status Scheduler::BeginFail(const std::string& worker_id, int64_t run_id, int64_t epoch) {
  Touch(worker_id);
  if (absl::Status s = CheckLease(worker_id, run_id, epoch); !s.ok()) return s;
  runs_.at(run_id).phase = RunPhase::kCommitting;
  return absl::OkStatus();
}

CommitVerdict Scheduler::FinishFail(int64_t run_id, const absl::Status& status,
                                    const std::string& reason) {
  auto it = runs_.find(run_id);
  if (it == runs_.end() || it->second.phase != RunPhase::kCommitting) return {};
  RunState& r = it->second;
  if (!status.ok()) return WriteFailed(run_id, r, status, nullptr, nullptr);
  CommitVerdict v = VerdictFor(run_id, r);
  v.kind = CommitVerdict::Kind::kDone;
  Release(r);
  r.phase = RunPhase::kFailed;
  r.error = reason;
  return v;
}

bool Scheduler::EnterDegraded(const std::string& cause) {
  if (degraded_) return false;
  degraded_ = DegradedState{cause, clock_->NowMs()};
  next_probe_ms_ = clock_->NowMs() + options_.degraded_probe_ms;
  return true;
}

std::optional<int64_t> Scheduler::LeaveDegraded() {
  if (!degraded_) return std::nullopt;
  const int64_t lasted = clock_->NowMs() - degraded_->since_ms;
  degraded_.reset();
  return lasted;
}

std::optional<std::vector<ParkedCommit>> Scheduler::TakeProbe() {
  if (degraded_) {
    const int64_t now = clock_->NowMs();
    if (now < next_probe_ms_) return std::nullopt;
    next_probe_ms_ = now + options_.degraded_probe_ms;
  } else if (parked_.empty()) {
    return std::nullopt;
  }
  std::vector<ParkedCommit> out;
  for (auto& [run_id, p] : parked_) out.push_back(std::move(p));
  parked_.clear();  // their runs stay 'committing' until FinishCommit
  return out;
}

std::vector<int64_t> Scheduler::Heartbeat(const std::string& worker_id,
                                          const std::vector<std::pair<int64_t, int64_t>>& held) {
  Touch(worker_id);
  std::vector<int64_t> lost;
  const int64_t expires = clock_->NowMs() + options_.lease_ms;
  for (const auto& [run_id, epoch] : held) {
    auto it = runs_.find(run_id);
    if (it != runs_.end() && it->second.phase == RunPhase::kCommitting &&
        it->second.epoch == epoch && it->second.worker_id == worker_id) {
      continue;  // being committed: still the worker's
    }
    if (!CheckLease(worker_id, run_id, epoch).ok()) {
      lost.push_back(run_id);
      continue;
    }
    it->second.expires_ms = expires;
  }
  return lost;
}

std::vector<Expiry> Scheduler::ExpireLeases() {
  const int64_t now = clock_->NowMs();
  std::vector<Expiry> expired;
  for (auto& [run_id, r] : runs_) {
    if (r.phase != RunPhase::kLeased || r.expires_ms > now) continue;
    Expiry e;
    e.run_id = run_id;
    e.attempts = ++r.attempts;
    const std::string worker = r.worker_id;
    Release(r);
    if (r.attempts >= options_.max_attempts) {
      r.phase = RunPhase::kFailed;
      r.error = absl::StrCat("lease expired ", r.attempts, " time(s) (max_attempts ",
                             options_.max_attempts, "); last held by worker ", worker, " (epoch ",
                             r.epoch, ")");
      e.failed = true;
      e.error = r.error;
    } else {
      r.phase = RunPhase::kPending;
      queue_.push_back(run_id);
    }
    expired.push_back(std::move(e));
  }
  std::sort(expired.begin(), expired.end(),
            [](const Expiry& a, const Expiry& b) { return a.run_id < b.run_id; });
  return expired;
}

int64_t Scheduler::Cancel(int64_t sweep_id) {
  auto it = sweeps_.find(sweep_id);
  if (it == sweeps_.end()) return 0;
  int64_t n = 0;
  for (int64_t run_id : it->second.run_ids) {
    RunState& r = runs_.at(run_id);
    if (r.phase == RunPhase::kPending || r.phase == RunPhase::kLeased) {
      r.phase = RunPhase::kCancelled;
      Release(r);
      ++n;
    }
  }
  return n;
}

int64_t Scheduler::Requeue(const std::vector<store::RunRow>& rows, std::vector<v1::RunSpec> specs) {
  int64_t n = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    auto it = runs_.find(rows[i].run_id);
    if (it == runs_.end()) continue;
    RunState& r = it->second;
    if (r.phase != RunPhase::kFailed && r.phase != RunPhase::kCancelled) continue;
    r.phase = RunPhase::kPending;
    r.attempts = rows[i].attempts;
    r.error.clear();
    if (i < specs.size()) r.spec = std::move(specs[i]);
    queue_.push_back(rows[i].run_id);
    ++n;
  }
  return n;
}

std::vector<int64_t> Scheduler::SweepsOf(int64_t run_id) const {
  auto it = runs_.find(run_id);
  return it == runs_.end() ? std::vector<int64_t>() : it->second.sweeps;
}

std::optional<SweepProgress> Scheduler::Progress(int64_t sweep_id) const {
  auto it = sweeps_.find(sweep_id);
  if (it == sweeps_.end()) return std::nullopt;
  SweepProgress p;
  p.sweep_id = sweep_id;
  p.name = it->second.name;
  for (int64_t run_id : it->second.run_ids) {
    const RunState& r = runs_.at(run_id);
    ++p.total;
    p.trials_total += r.trials;
    switch (r.phase) {
      case RunPhase::kPending:
        ++p.pending;
        break;
      case RunPhase::kLeased:
      case RunPhase::kCommitting:
        ++p.running;
        break;
      case RunPhase::kDone:
        ++p.done;
        p.trials_done += r.trials;
        break;
      case RunPhase::kFailed:
        ++p.failed;
        if (p.failures.size() < 10) p.failures.push_back(absl::StrCat(r.run_key, ": ", r.error));
        break;
      case RunPhase::kCancelled:
        ++p.cancelled;
        break;
    }
  }
  return p;
}

std::vector<SweepProgress> Scheduler::Progress() const {
  std::vector<SweepProgress> all;
  for (const auto& [id, s] : sweeps_) all.push_back(*Progress(id));
  return all;
}

bool Scheduler::Idle() const {
  for (const auto& [id, r] : runs_) {
    if (r.phase == RunPhase::kPending || r.phase == RunPhase::kLeased ||
        r.phase == RunPhase::kCommitting) {
      return false;
    }
  }
  return true;
}

std::optional<RunPhase> Scheduler::PhaseOf(int64_t run_id) const {
  auto it = runs_.find(run_id);
  if (it == runs_.end()) return std::nullopt;
  return it->second.phase;
}

int64_t Scheduler::EpochOf(int64_t run_id) const {
  auto it = runs_.find(run_id);
  return it == runs_.end() ? 0 : it->second.epoch;
}

}  // namespace mmrl::farm
