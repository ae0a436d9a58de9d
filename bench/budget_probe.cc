// budget_probe: the two measurements behind the coordinator's buffer budgets
// (server/farm/scheduler.h SchedulerOptions::max_run_bytes, max_worker_bytes).
//
//   budget_probe sizes SWEEP.json...
//     Executes one seed of every distinct configuration of each sweep (the
//     runs differ by seed only in what they buffer: the same trials,
//     snapshots and traces) and prints what its lease would buffer in the
//     coordinator (server/farm/codec.h BufferedBytes), the largest first;
//     and checks every trial and snapshot against the run's MetricsRules
//     (runner/metrics_rules.h), as the coordinator does, counting refusals,
//     and times making those rules (once per lease, under its lock).
//   budget_probe flood --target HOST:PORT [--messages N] [--snapshots S] [--values V]
//     Issue 10 item 2's attack, as a raw client of proto/mmrl/v1/farm.proto:
//     submits a one-run 5-trial hunting sweep, registers, leases the run and
//     streams N snapshot-only messages (num_trials 0, S snapshots of V values
//     each; default 20 x 3900 x 2000, ~62 MB a message), one stream per
//     message, printing each call's status. Read the coordinator's VmHWM
//     (/proc/PID/status) afterwards.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "base/flags.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/execute.h"
#include "runner/metrics_rules.h"
#include "runner/sweep.h"
#include "server/farm/codec.h"

namespace {

using namespace mmrl;

int Sizes(const std::vector<std::string>& files) {
  struct Row {
    std::string sweep, key;
    int64_t bytes;
    double seconds;
    double rules_us;
  };
  std::vector<Row> rows;
  int64_t refused = 0;
  for (const std::string& file : files) {
    absl::StatusOr<v1::Sweep> sweep = runner::ReadSweepFile(file);
    if (!sweep.ok()) {
      std::cerr << sweep.status() << "\n";
      return 1;
    }
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
    if (!runs.ok()) {
      std::cerr << runs.status() << "\n";
      return 1;
    }
    std::map<std::string, const runner::ExpandedRun*> configs;  // run key without the seed
    for (const runner::ExpandedRun& r : *runs) {
      configs.try_emplace(r.run_key.substr(0, r.run_key.rfind("/seed=")), &r);
    }
    for (const auto& [key, r] : configs) {
      const auto start = std::chrono::steady_clock::now();
      absl::StatusOr<RunResult> result = runner::ExecuteRun(r->spec);
      if (!result.ok()) {
        std::cerr << key << ": " << result.status() << "\n";
        return 1;
      }
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      // What making the rules costs (once per lease, under the scheduler's lock).
      const auto rules_start = std::chrono::steady_clock::now();
      constexpr int kRulesReps = 20;
      for (int i = 1; i < kRulesReps; ++i) (void)runner::MetricsRulesOf(r->spec);
      absl::StatusOr<runner::MetricsRules> rules = runner::MetricsRulesOf(r->spec);
      const double rules_us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - rules_start)
              .count() /
          kRulesReps;
      if (!rules.ok()) {
        std::cerr << key << ": " << rules.status() << "\n";
        return 1;
      }
      for (const TrialMetrics& t : result->trials) {
        if (absl::Status s = runner::CheckTrial(*rules, t); !s.ok()) {
          std::cerr << key << ": refused: " << s << "\n";
          ++refused;
        }
      }
      for (const ModuleSnapshot& snap : result->snapshots) {
        if (absl::Status s = runner::CheckSnapshot(*rules, snap); !s.ok()) {
          std::cerr << key << ": refused: " << s << "\n";
          ++refused;
        }
      }
      rows.push_back({sweep->name(), key, farm::BufferedBytes(result->trials, result->snapshots),
                      seconds, rules_us});
    }
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.bytes > b.bytes; });
  std::printf("%12s  %8s  %8s  %-14s %s\n", "bytes", "run s", "rules us", "sweep", "configuration");
  for (const Row& r : rows) {
    std::printf("%12lld  %8.2f  %8.1f  %-14s %s\n", static_cast<long long>(r.bytes), r.seconds,
                r.rules_us, r.sweep.c_str(), r.key.c_str());
  }
  std::printf("%zu configurations; trials or snapshots refused by their rules: %lld\n", rows.size(),
              static_cast<long long>(refused));
  return refused == 0 ? 0 : 1;
}

int Flood(const std::string& target, int messages, int snapshots, int values) {
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateChannel(target, grpc::InsecureChannelCredentials());  // loopback, no token
  auto client = v1::FarmClient::NewStub(channel);
  auto worker = v1::FarmWorker::NewStub(channel);
  {
    grpc::ClientContext ctx;
    v1::SubmitSweepRequest req;
    req.set_sweep_json(
        R"({"name": "flood", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
            "seeds": 1, "trials": 5}]})");
    v1::SubmitSweepResponse resp;
    const grpc::Status s = client->SubmitSweep(&ctx, req, &resp);
    if (!s.ok()) {
      std::cerr << "SubmitSweep: " << s.error_message() << "\n";
      return 1;
    }
  }
  std::string worker_id;
  {
    grpc::ClientContext ctx;
    v1::RegisterRequest req;
    req.set_name("flood");
    req.set_threads(1);
    for (const std::string& f : farm::TrialScalarFields()) req.add_trial_scalar_fields(f);
    for (const std::string& f : farm::TrialModuleFields()) req.add_trial_module_fields(f);
    for (const std::string& f : farm::TrialEpochFields()) req.add_trial_epoch_fields(f);
    v1::RegisterResponse resp;
    const grpc::Status s = worker->Register(&ctx, req, &resp);
    if (!s.ok()) {
      std::cerr << "Register: " << s.error_message() << "\n";
      return 1;
    }
    worker_id = resp.worker_id();
  }
  v1::Lease lease;
  {
    grpc::ClientContext ctx;
    v1::LeaseRunsRequest req;
    req.set_worker_id(worker_id);
    req.set_max_runs(1);
    v1::LeaseRunsResponse resp;
    const grpc::Status s = worker->LeaseRuns(&ctx, req, &resp);
    if (!s.ok() || resp.leases_size() != 1) {
      std::cerr << "LeaseRuns: " << s.error_message() << " (" << resp.leases_size()
                << " leases; is a sweep already pending?)\n";
      return 1;
    }
    lease = resp.leases(0);
  }
  v1::MetricsBatch batch;
  batch.set_worker_id(worker_id);
  v1::RunMetrics* run = batch.add_runs();
  run->set_run_id(lease.run_id());
  run->set_epoch(lease.epoch());
  for (int k = 0; k < snapshots; ++k) {
    v1::Snapshot* snap = run->add_snapshots();
    snap->set_trial(5);
    snap->set_module(0);
    snap->set_kind("value");
    snap->mutable_values()->Resize(values, 0.5);
  }
  std::printf("message: %zu bytes on the wire\n", batch.ByteSizeLong());
  int accepted = 0;
  for (int m = 0; m < messages; ++m) {
    {  // keep the lease alive
      grpc::ClientContext ctx;
      v1::HeartbeatRequest req;
      req.set_worker_id(worker_id);
      v1::RunRef* ref = req.add_held();
      ref->set_run_id(lease.run_id());
      ref->set_epoch(lease.epoch());
      v1::HeartbeatResponse resp;
      worker->Heartbeat(&ctx, req, &resp);
    }
    grpc::ClientContext ctx;
    v1::StreamMetricsResponse resp;
    auto writer = worker->StreamMetrics(&ctx, &resp);
    writer->Write(batch);
    writer->WritesDone();
    const grpc::Status s = writer->Finish();
    accepted += s.ok() && resp.rejected_size() == 0 ? 1 : 0;
    std::printf("message %d: %s %s\n", m + 1,
                s.ok() ? "OK" : std::to_string(s.error_code()).c_str(),
                s.error_message().substr(0, 160).c_str());
  }
  std::printf("accepted %d of %d messages\n", accepted, messages);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() >= 2 && args[0] == "sizes") {
    return Sizes(std::vector<std::string>(args.begin() + 1, args.end()));
  }
  if (!args.empty() && args[0] == "flood") {
    const std::vector<FlagSpec> flags = {{"target", "HOST:PORT", "the coordinator"},
                                         {"messages", "N", "messages to send (default 20)"},
                                         {"snapshots", "S", "snapshots per message (default 3900)"},
                                         {"values", "V", "values per snapshot (default 2000)"}};
    absl::StatusOr<ParsedArgs> parsed =
        ParseArgs(std::vector<std::string>(args.begin() + 1, args.end()), flags);
    if (!parsed.ok() || !parsed->Get("target")) {
      std::cerr << "budget_probe flood --target HOST:PORT [options]\n" << FlagHelp(flags);
      return 2;
    }
    auto get = [&](const char* name, int fallback) {
      return parsed->Get(name) ? std::stoi(*parsed->Get(name)) : fallback;
    };
    return Flood(*parsed->Get("target"), get("messages", 20), get("snapshots", 3900),
                 get("values", 2000));
  }
  std::cerr << "usage: budget_probe sizes SWEEP.json... | budget_probe flood --target HOST:PORT\n";
  return 2;
}
