// The attacks that lease runs or write metrics: greedy (item 3), poison
// (item 1), snapshots (item 2). See attacks.h.
#include <signal.h>

#include <algorithm>
#include <iostream>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "runner/execute.h"
#include "server/farm/codec.h"
#include "tests/abuse/attacks.h"

namespace mmrl::abuse {
namespace {

// A run id no sweep of the suite reaches (issue 10 used 999999).
constexpr int64_t kUnleasedRunId = 999999;

// One entry of `n` well-formed trials first_trial.. (steps 1, no modules)
// plus `names` junk named scalars called "<prefix>_<j>".
v1::RunMetrics JunkEntry(int64_t run_id, int64_t epoch, int n, int names,
                         const std::string& prefix) {
  v1::RunMetrics run;
  run.set_run_id(run_id);
  run.set_epoch(epoch);
  run.set_first_trial(1);
  run.set_num_trials(n);
  for (size_t c = 0; c < farm::TrialScalarFields().size(); ++c) {
    v1::Column* column = run.add_scalars();
    for (int i = 0; i < n; ++i) column->add_values(c == 0 ? 1 : 0);  // steps 1, the rest 0
  }
  for (size_t c = 0; c < farm::TrialModuleFields().size(); ++c) {
    v1::ModuleColumn* column = run.add_modules();
    for (int i = 0; i < n; ++i) column->add_counts(0);
  }
  for (int j = 0; j < names; ++j) {
    v1::NamedColumn* column = run.add_named_scalars();
    column->set_name(absl::StrCat(prefix, "_", j));
    for (int i = 0; i < n; ++i) column->add_values(0.25 * j);
  }
  return run;
}

std::set<int64_t> RejectedIds(const v1::StreamMetricsResponse& resp) {
  std::set<int64_t> ids;
  for (const v1::RunAck& a : resp.rejected()) ids.insert(a.run_id());
  return ids;
}

// The lease at `index` of the file named by --leases; exit 2 if missing.
HeldLease LeaseAt(const ParsedArgs& args, size_t index) {
  absl::StatusOr<std::vector<HeldLease>> leases = ReadLeases(StringFlag(args, "leases", true));
  if (!leases.ok() || leases->size() <= index) {
    std::cerr << "abuse_client: lease " << index << " not in the lease file"
              << (leases.ok() ? "" : absl::StrCat(": ", leases.status().message())) << "\n";
    std::exit(2);
  }
  return (*leases)[index];
}

}  // namespace

int Greedy(const Farm& farm, const ParsedArgs& args) {
  Checker c("greedy");
  const std::string out = StringFlag(args, "leases-out", true);
  const int cap1 = static_cast<int>(IntFlag(args, "expect-cap-1", 2, 0, 4096));
  const int cap256 = static_cast<int>(IntFlag(args, "expect-cap-256", 256, 0, 4096));
  v1::RegisterResponse reg;
  grpc::Status s = Register(farm, "greedy-0", 0, &reg);
  c.Expect(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
           "Register(threads 0): " + CodeName(s.error_code()) + ", want INVALID_ARGUMENT");
  s = Register(farm, "greedy-257", 257, &reg);
  c.Expect(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
           "Register(threads 257): " + CodeName(s.error_code()) + ", want INVALID_ARGUMENT");

  struct Holder {
    int threads;
    int expected;
    std::string worker_id;
    int64_t heartbeat_ms = 1000;
    std::vector<v1::Lease> leases;
  };
  std::vector<Holder> holders = {{1, cap1, "", 1000, {}}, {256, cap256, "", 1000, {}}};
  for (Holder& h : holders) {
    s = Register(farm, absl::StrCat("greedy-", h.threads), h.threads, &reg);
    if (!c.Expect(s.ok(), absl::StrCat("Register(threads ", h.threads,
                                       "): ", CodeName(s.error_code()), " ", s.error_message()))) {
      return c.ExitCode();
    }
    h.worker_id = reg.worker_id();
    h.heartbeat_ms = std::max<int64_t>(reg.heartbeat_ms(), 10);
    v1::LeaseRunsResponse resp;
    for (int bad : {0, 1025}) {
      s = Lease(farm, h.worker_id, bad, &resp);
      c.Expect(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
               absl::StrCat("LeaseRuns(max_runs ", bad, "): ", CodeName(s.error_code()),
                            ", want INVALID_ARGUMENT"));
    }
    resp.Clear();
    s = Lease(farm, h.worker_id, 1024, &resp);
    c.Expect(s.ok() && resp.leases_size() == h.expected,
             absl::StrCat("threads ", h.threads,
                          ", LeaseRuns(max_runs 1024): ", CodeName(s.error_code()), ", ",
                          resp.leases_size(), " leases granted, want the cap ", h.expected));
    h.leases.assign(resp.leases().begin(), resp.leases().end());
    resp.Clear();
    s = Lease(farm, h.worker_id, 1024, &resp);
    c.Expect(s.ok() && resp.leases_size() == 0 && resp.retry_after_ms() > 0,
             absl::StrCat("threads ", h.threads, ", at its cap, LeaseRuns(max_runs 1024) again: ",
                          CodeName(s.error_code()), ", ", resp.leases_size(),
                          " leases, retry_after_ms ", resp.retry_after_ms(), " (want none, > 0)"));
    for (const v1::Lease& l : resp.leases()) h.leases.push_back(l);  // keep what it got anyway
  }
  std::vector<HeldLease> held;
  for (const Holder& h : holders) {
    for (const v1::Lease& l : h.leases) {
      held.push_back({h.worker_id, l.run_id(), l.epoch(), TrialsOf(l), l.run_key()});
    }
  }
  for (const Holder& h : holders) {
    for (const v1::Lease& l : h.leases) {
      if (absl::Status w = WriteSpec(out, l.run_id(), l.spec()); !w.ok()) {
        c.Expect(false, std::string(w.message()));
        return c.ExitCode();
      }
    }
  }
  if (absl::Status w = WriteLeases(out, held); !w.ok()) {
    c.Expect(false, std::string(w.message()));
    return c.ExitCode();
  }
  std::cout << "holding " << held.size() << " leases until SIGTERM" << std::endl;

  // Keep every lease alive, never run or complete one, until a signal (the
  // driver's SIGTERM); then leave them to lease expiry, as a killed worker.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  const int64_t period_ms = std::min(holders[0].heartbeat_ms, holders[1].heartbeat_ms);
  int64_t lost = 0;
  int beats = 0;
  for (;;) {
    timespec wait{period_ms / 1000, (period_ms % 1000) * 1000000};
    if (sigtimedwait(&signals, nullptr, &wait) > 0) break;
    for (Holder& h : holders) {
      v1::HeartbeatRequest req;
      req.set_worker_id(h.worker_id);
      for (const v1::Lease& l : h.leases) {
        v1::RunRef* ref = req.add_held();
        ref->set_run_id(l.run_id());
        ref->set_epoch(l.epoch());
      }
      v1::HeartbeatResponse resp;
      grpc::ClientContext ctx;
      Prepare(farm, &ctx);
      s = farm.worker->Heartbeat(&ctx, req, &resp);
      if (!s.ok()) {
        c.Expect(false,
                 absl::StrCat("Heartbeat: ", CodeName(s.error_code()), ": ", s.error_message()));
        return c.ExitCode();
      }
      const std::set<int64_t> gone(resp.lost_run_ids().begin(), resp.lost_run_ids().end());
      lost += static_cast<int64_t>(gone.size());
      std::erase_if(h.leases, [&](const v1::Lease& l) { return gone.count(l.run_id()) > 0; });
    }
    ++beats;
  }
  c.Note(absl::StrCat(beats, " heartbeats; ", lost, " lease(s) lost while held; ",
                      holders[0].leases.size() + holders[1].leases.size(),
                      " left to lease expiry"));
  return c.ExitCode();
}

int Poison(const Farm& farm, const ParsedArgs& args) {
  Checker c("poison");
  const int messages = static_cast<int>(IntFlag(args, "messages", 100, 1, 100000));
  const int max_run_id = static_cast<int>(IntFlag(args, "max-run-id", 64, 1, 1024));
  const int names = farm::kMaxNamedColumns;  // 64 per message, as in issue 10
  v1::RegisterResponse reg;
  grpc::Status s = Register(farm, "poisoner", 1, &reg);
  if (!c.Expect(s.ok(), "Register: " + CodeName(s.error_code()) + " " + s.error_message()))
    return c.ExitCode();
  const std::string me = reg.worker_id();

  // (a) A run id nobody holds: every message refused, nothing of it kept
  // (before the fix its names filled a process-wide table of 4096).
  int refused = 0;
  std::string first_error;
  for (int m = 0; m < messages; ++m) {
    v1::MetricsBatch batch;
    batch.set_worker_id(me);
    *batch.add_runs() = JunkEntry(kUnleasedRunId, 1, 50, names, absl::StrCat("junk", m));
    v1::StreamMetricsResponse resp;
    s = Stream(farm, {&batch}, &resp);
    const std::set<int64_t> rejected = RejectedIds(resp);
    if (s.ok() && resp.trials_accepted() == 0 && rejected == std::set<int64_t>{kUnleasedRunId}) {
      ++refused;
      if (first_error.empty()) first_error = resp.rejected(0).error();
    } else if (refused == m) {
      c.Expect(false, absl::StrCat("message ", m, " for unleased run ", kUnleasedRunId, ": ",
                                   CodeName(s.error_code()), ", ", resp.trials_accepted(),
                                   " trials accepted, ", rejected.size(), " rejected"));
    }
  }
  c.Expect(refused == messages,
           absl::StrCat(refused, "/", messages, " messages of ", names,
                        " junk names for unleased run ", kUnleasedRunId, " refused one by one (",
                        messages * names, " names; '", first_error, "')"));

  // (b) Every run id of the suite's sweeps in one message, as this worker
  // (holding none of them), then the greedy holder's runs under its own id
  // with stale epochs: all rejected, none of those leases touched.
  {
    v1::MetricsBatch batch;
    batch.set_worker_id(me);
    for (int id = 1; id <= max_run_id; ++id) {
      *batch.add_runs() = JunkEntry(id, 1, 5, names, absl::StrCat("foreign", id));
    }
    v1::StreamMetricsResponse resp;
    s = Stream(farm, {&batch}, &resp);
    c.Expect(s.ok() && resp.trials_accepted() == 0 &&
                 static_cast<int>(RejectedIds(resp).size()) == max_run_id,
             absl::StrCat("junk for run ids 1..", max_run_id, " (other workers' leases): ",
                          CodeName(s.error_code()), ", ", resp.trials_accepted(),
                          " trials accepted, ", RejectedIds(resp).size(), " runs rejected"));
  }
  absl::StatusOr<std::vector<HeldLease>> held = ReadLeases(StringFlag(args, "leases", true));
  if (!c.Expect(held.ok() && !held->empty(), "the greedy holder's lease file has leases")) {
    return c.ExitCode();
  }
  {
    v1::MetricsBatch batch;
    batch.set_worker_id(held->front().worker_id);
    int entries = 0;
    for (const HeldLease& l : *held) {
      if (l.worker_id != held->front().worker_id) continue;
      *batch.add_runs() =
          JunkEntry(l.run_id, l.epoch + 1000, 1, names, absl::StrCat("stale", l.run_id));
      ++entries;
    }
    v1::StreamMetricsResponse resp;
    s = Stream(farm, {&batch}, &resp);
    c.Expect(
        s.ok() && resp.trials_accepted() == 0 &&
            static_cast<int>(RejectedIds(resp).size()) == entries,
        absl::StrCat("junk under the holder's id with stale epochs: ", CodeName(s.error_code()),
                     ", ", RejectedIds(resp).size(), "/", entries, " rejected"));
  }

  // (c) The holder's own lease: the run's real trials (run here), each time
  // with as many new junk names as a message may carry, until the run's
  // limit (kMaxNamesPerRun) is passed. The message that passes it is refused
  // with RESOURCE_EXHAUSTED; the ones before it are accepted.
  const HeldLease& own = held->front();
  absl::StatusOr<v1::RunSpec> spec = ReadSpec(StringFlag(args, "leases", true), own.run_id);
  if (!c.Expect(spec.ok(), "the spec of run " + std::to_string(own.run_id))) return c.ExitCode();
  absl::StatusOr<RunResult> result = runner::ExecuteRun(*spec);
  if (!c.Expect(result.ok(), "the run itself runs")) return c.ExitCode();
  v1::RunMetrics real;
  farm::EncodeTrials(result->trials, &real);
  real.set_run_id(own.run_id);
  real.set_epoch(own.epoch);
  std::set<std::string> base;  // the names an honest report of the run brings
  for (const v1::NamedColumn& col : real.named_scalars()) base.insert(col.name());
  for (const v1::NamedModuleColumn& col : real.named_module_scalars()) base.insert(col.name());
  for (const v1::Trace& t : real.traces()) base.insert(t.columns().begin(), t.columns().end());
  const int junk = farm::kMaxNamedColumns - real.named_scalars_size();
  int crossing = 0;  // the first message that takes the run past the limit
  while (base.size() + static_cast<size_t>(junk) * (crossing + 1) <= farm::kMaxNamesPerRun) {
    ++crossing;
  }
  std::string seen;
  bool as_expected = true;
  for (int m = 0; m <= crossing; ++m) {
    v1::MetricsBatch batch;
    batch.set_worker_id(own.worker_id);
    v1::RunMetrics* entry = batch.add_runs();
    *entry = real;
    for (int j = 0; j < junk; ++j) {
      v1::NamedColumn* column = entry->add_named_scalars();
      column->set_name(absl::StrCat("own", m, "_", j));
      column->mutable_values()->Resize(real.num_trials(), 0.5);
    }
    v1::StreamMetricsResponse resp;
    s = Stream(farm, {&batch}, &resp);
    const bool ok = m < crossing ? s.ok() && resp.rejected_size() == 0
                                 : s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED;
    as_expected = as_expected && ok;
    absl::StrAppend(&seen, m == 0 ? "" : ", ", CodeName(s.error_code()));
  }
  c.Expect(as_expected,
           absl::StrCat("run ", own.run_id, " (", own.run_key, "): its ", real.num_trials(),
                        " trials (", base.size(), " names) with ", junk,
                        " new names a message, limit ", farm::kMaxNamesPerRun, " per run: ", seen,
                        " (want OK until message ", crossing + 1, ", then RESOURCE_EXHAUSTED)"));
  return c.ExitCode();
}

int Snapshots(const Farm& farm, const ParsedArgs& args) {
  Checker c("snapshots");
  const HeldLease lease =
      LeaseAt(args, static_cast<size_t>(IntFlag(args, "lease-index", 1, 0, 4095)));
  const int messages = static_cast<int>(IntFlag(args, "messages", 24, 1, 1000));
  const int per_message = static_cast<int>(IntFlag(args, "snapshots", 3900, 1, 4096));
  const int values = static_cast<int>(IntFlag(args, "values", 2000, 1, 1 << 20));
  v1::MetricsBatch batch;
  batch.set_worker_id(lease.worker_id);
  v1::RunMetrics* run = batch.add_runs();
  run->set_run_id(lease.run_id);
  run->set_epoch(lease.epoch);
  run->set_num_trials(0);  // snapshots only
  for (int k = 0; k < per_message; ++k) {
    v1::Snapshot* snap = run->add_snapshots();
    snap->set_trial(1);
    snap->set_module(k % 4);
    snap->set_kind("value");
    snap->mutable_values()->Resize(values, 0.5);
  }
  const double mb = static_cast<double>(batch.ByteSizeLong()) / 1e6;
  std::vector<const v1::MetricsBatch*> batches(static_cast<size_t>(messages), &batch);
  v1::StreamMetricsResponse resp;
  int written = 0;
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status s = Stream(farm, batches, &resp, &written);
  c.Note(absl::StrCat(written, " of ", messages, " messages of ", per_message, " x ", values,
                      " values (", mb, " MB each) written to run ", lease.run_id, " in ",
                      MsSince(start), " ms; ", CodeName(s.error_code()), ": ", s.error_message()));
  // The run's byte budget refuses the flood, before it decodes a message
  // bigger than the budget (so before it checks the snapshots' kinds).
  c.Expect(s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED,
           absl::StrCat("snapshot-only flood of ", messages, " x ", mb, " MB to one lease: ",
                        CodeName(s.error_code()), ", want RESOURCE_EXHAUSTED"));
  return c.ExitCode();
}

}  // namespace mmrl::abuse
