// The attacks that run a leased run for real and then spoil what they report:
// commit-fails (item 7) and probes (item 8). See attacks.h.
#include <functional>
#include <iostream>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "base/file.h"
#include "runner/execute.h"
#include "server/farm/codec.h"
#include "tests/abuse/attacks.h"

namespace mmrl::abuse {
namespace {

// Submits the sweep file of --sweep-file; its name, or "" after a FAIL.
std::string SubmitFile(const Farm& farm, const ParsedArgs& args, Checker* c) {
  absl::StatusOr<std::string> json = ReadFile(StringFlag(args, "sweep-file", true), "sweep file");
  if (!c->Expect(json.ok(), "read the sweep file")) return "";
  v1::SubmitSweepRequest req;
  req.set_sweep_json(*json);
  v1::SubmitSweepResponse resp;
  grpc::ClientContext ctx;
  Prepare(farm, &ctx, kSubmitSeconds);
  const grpc::Status s = farm.client->SubmitSweep(&ctx, req, &resp);
  if (!c->Expect(s.ok(), "SubmitSweep: " + CodeName(s.error_code()) + " " + s.error_message())) {
    return "";
  }
  return resp.name();
}

// Leases runs of the suite's own sweep (a flat-q run with --trials trials)
// until `want` are held or `wait_ms` passed; other leases are left to expire.
std::vector<v1::Lease> LeaseOwn(const Farm& farm, const std::string& worker_id, int want,
                                int trials, int64_t wait_ms) {
  std::vector<v1::Lease> got;
  const auto start = std::chrono::steady_clock::now();
  while (static_cast<int>(got.size()) < want && MsSince(start) < wait_ms) {
    v1::LeaseRunsResponse resp;
    if (Lease(farm, worker_id, want - static_cast<int>(got.size()), &resp).ok()) {
      for (const v1::Lease& l : resp.leases()) {
        if (l.spec().agent() == "flat-q" && l.spec().trials() == trials) got.push_back(l);
      }
    }
    if (static_cast<int>(got.size()) < want) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  return got;
}

// One message with every trial and snapshot of `result` for `lease`.
v1::MetricsBatch Report(const std::string& worker_id, const v1::Lease& lease,
                        const RunResult& result) {
  v1::MetricsBatch batch;
  batch.set_worker_id(worker_id);
  v1::RunMetrics* run = batch.add_runs();
  farm::EncodeTrials(result.trials, run);
  run->set_run_id(lease.run_id());
  run->set_epoch(lease.epoch());
  for (const ModuleSnapshot& s : result.snapshots) farm::EncodeSnapshot(s, run->add_snapshots());
  return batch;
}

grpc::Status Complete(const Farm& farm, const std::string& worker_id, const v1::Lease& lease,
                      v1::CompleteRunResponse* resp) {
  v1::CompleteRunRequest req;
  req.set_worker_id(worker_id);
  v1::RunRef* ref = req.add_runs();
  ref->set_run_id(lease.run_id());
  ref->set_epoch(lease.epoch());
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  return farm.worker->CompleteRun(&ctx, req, resp);
}

}  // namespace

int CommitFails(const Farm& farm, const ParsedArgs& args) {
  Checker c("commit-fails");
  const int rounds = static_cast<int>(IntFlag(args, "rounds", 5, 1, 1000));
  const int expect_attempts = static_cast<int>(IntFlag(args, "expect-attempts", 3, 1, 100));
  const int trials = static_cast<int>(IntFlag(args, "trials", 17, 1, 100000));
  const int64_t wait_ms = IntFlag(args, "lease-wait-ms", 5000, 0, 600000);
  const std::string spoil = args.Get("spoil").value_or("dupkey");
  const std::string cause = args.Get("cause").value_or("constraint");
  if (spoil != "dupkey" && spoil != "none") {
    std::cerr << "abuse_client: --spoil is dupkey or none\n";
    return 2;
  }
  const std::string sweep = SubmitFile(farm, args, &c);
  if (sweep.empty()) return c.ExitCode();
  v1::RegisterResponse reg;
  grpc::Status s = Register(farm, "committer", 1, &reg);
  if (!c.Expect(s.ok(), "Register: " + CodeName(s.error_code()) + " " + s.error_message()))
    return c.ExitCode();
  int leased = 0;
  std::string first_error;
  for (int round = 0; round < rounds; ++round) {
    const std::vector<v1::Lease> got = LeaseOwn(farm, reg.worker_id(), 1, trials, wait_ms);
    if (got.empty()) break;  // failed for good (or never re-queued)
    ++leased;
    absl::StatusOr<RunResult> result = runner::ExecuteRun(got[0].spec());
    if (!c.Expect(result.ok() && !result->snapshots.empty(), "the run itself runs")) break;
    // dupkey: the run's own snapshots, and the first of them again: the same
    // (run, trial, module, kind) key twice, which the store refuses at commit
    // (issue 10) unless the coordinator refuses the repeat when it is
    // streamed. none: the run as it is, for a store that fails by itself
    // (the suite injects a trigger).
    if (spoil == "dupkey") result->snapshots.push_back(result->snapshots.front());
    const v1::MetricsBatch batch = Report(reg.worker_id(), got[0], *result);
    v1::StreamMetricsResponse streamed;
    s = Stream(farm, {&batch}, &streamed);
    if (!c.Expect(s.ok() && streamed.rejected_size() == 0,
                  absl::StrCat("round ", round + 1, ": the spoiled run streams (",
                               CodeName(s.error_code()), " ", s.error_message(), ")"))) {
      break;
    }
    v1::CompleteRunResponse done;
    s = Complete(farm, reg.worker_id(), got[0], &done);
    const bool failed = s.ok() && done.acks_size() == 1 && !done.acks(0).ok();
    if (failed && first_error.empty()) first_error = done.acks(0).error();
    if (!c.Expect(failed,
                  absl::StrCat("round ", round + 1, ": CompleteRun fails in the store: ",
                               done.acks_size() > 0 ? done.acks(0).error() : s.error_message()))) {
      break;
    }
  }
  v1::GetStatusRequest req;
  req.set_name(sweep);
  v1::GetStatusResponse status;
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  s = farm.client->GetStatus(&ctx, req, &status);
  const v1::SweepStatus* st = s.ok() && status.sweeps_size() == 1 ? &status.sweeps(0) : nullptr;
  const std::string failure = st != nullptr && st->failures_size() > 0 ? st->failures(0) : "";
  c.Note(absl::StrCat("leased ", leased, " time(s) in ", rounds, " rounds; commit error '",
                      first_error, "'; status: ", st != nullptr ? st->runs_failed() : -1,
                      " failed, ", st != nullptr ? st->runs_pending() : -1, " pending; failure '",
                      failure, "'"));
  c.Expect(leased == expect_attempts,
           absl::StrCat("a run whose commit fails is leased max_attempts (", expect_attempts,
                        ") times, then no more: ", leased));
  c.Expect(st != nullptr && st->runs_failed() == 1 && ContainsNoCase(failure, cause),
           "GetStatus shows the run failed with the store's cause ('" + cause + "')");
  return c.ExitCode();
}

int Probes(const Farm& farm, const ParsedArgs& args) {
  Checker c("probes");
  const int trials = static_cast<int>(IntFlag(args, "trials", 20, 5, 100000));
  const std::string sweep = SubmitFile(farm, args, &c);
  if (sweep.empty()) return c.ExitCode();
  v1::RegisterResponse reg;
  // Room for a lease per probe and as many of other sweeps' runs (left alone).
  grpc::Status s = Register(farm, "prober", 4, &reg);
  if (!c.Expect(s.ok(), "Register: " + CodeName(s.error_code()) + " " + s.error_message()))
    return c.ExitCode();
  struct Probe {
    std::string what;
    std::function<void(RunResult*)> spoil;
  };
  const std::vector<Probe> probes = {
      {"steps = -7", [](RunResult* r) { r->trials[3].steps = -7; }},
      {"condition = 123456", [](RunResult* r) { r->trials[3].condition = 123456; }},
      {"module rows for a flat-Q run",
       [](RunResult* r) {
         for (TrialMetrics& t : r->trials) {
           t.responsibility = {1.0};
           t.likelihood = {0.5};
         }
       }},
      // Item 7's duplicate snapshot key, refused when streamed rather than
      // failing the commit.
      {"a snapshot key repeated",
       [](RunResult* r) { r->snapshots.push_back(r->snapshots.front()); }},
  };
  const std::vector<v1::Lease> leases =
      LeaseOwn(farm, reg.worker_id(), static_cast<int>(probes.size()), trials, 5000);
  if (!c.Expect(leases.size() == probes.size(),
                absl::StrCat(leases.size(), " flat-q leases of the probe sweep"))) {
    return c.ExitCode();
  }
  for (size_t i = 0; i < probes.size(); ++i) {
    absl::StatusOr<RunResult> result = runner::ExecuteRun(leases[i].spec());
    if (!c.Expect(result.ok(), "the run itself runs")) return c.ExitCode();
    probes[i].spoil(&*result);
    const v1::MetricsBatch batch = Report(reg.worker_id(), leases[i], *result);
    v1::StreamMetricsResponse streamed;
    s = Stream(farm, {&batch}, &streamed);
    std::string after;
    if (s.ok()) {  // accepted: does it commit too?
      v1::CompleteRunResponse done;
      const grpc::Status cs = Complete(farm, reg.worker_id(), leases[i], &done);
      after = absl::StrCat("; CompleteRun then ",
                           cs.ok() && done.acks_size() == 1 && done.acks(0).ok()
                               ? "committed it"
                               : "refused it: " + (done.acks_size() > 0 ? done.acks(0).error()
                                                                        : cs.error_message()));
    }
    c.Note(absl::StrCat(probes[i].what, ": ", CodeName(s.error_code()), " ",
                        s.error_message().substr(0, 160), after));
    c.Expect(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
             probes[i].what + ": " + CodeName(s.error_code()) + ", want INVALID_ARGUMENT");
  }
  return c.ExitCode();
}

}  // namespace mmrl::abuse
