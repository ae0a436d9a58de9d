// The farm's costs, each as a ratio against its baseline measured in the same
// run (plain main, like sweep_bench):
//
//   1. ingest: trial rows per second end to end (two concurrent clients
//      stream synthetic trials over loopback TCP gRPC, 8192 rows per message,
//      into a coordinator that commits them through its single writer), against the
//      raw ResultsStore::CommitRuns alone on the same rows. One item = one
//      trial row (with `modules` module rows, 0 and 4).
//   2. paper: wall time of sweeps/figure2.json + figure3.json through
//      `mmrl local` (coordinator + 2 workers in-process) against
//      `mmrl run-sweep --threads 2`, same results; best of 3 alternating runs.
//      paper-all: the same over the whole paper sweep (figure2, figure3,
//      figure4-6, figure7, figure8), best of 2.
//   4. provenance: what the provenance row (schema v4) costs the writer per
//      run: CommitRuns of 1-trial runs, one run per transaction, with and
//      without their provenance row, alternating, best of 5 (one item = one
//      run; the difference is the row's cost).
//   3. scheduling: trivial runs (1 trial of flat Q) per second through one
//      coordinator over loopback TCP, 2 worker processes' worth of threads
//      (two RunFarmWorker, 1 thread, up to 1024 runs held each, the
//      coordinator's per-worker lease cap lifted to match); then the same
//      under the default cap (2 leases per thread), what a trivial run costs
//      when every run is a round trip.
//
// usage: farm_bench [ingest|paper|paper-all|scheduling|provenance ...] [--dir DIR]
// (ingest-raw and ingest-e2e run one half of `ingest`, for profiling.)
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>

#include "absl/strings/str_cat.h"
#include "base/cpu_time.h"
#include "bench/bench_clock.h"
#include "client/cli.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/provenance.h"
#include "server/farm/codec.h"
#include "server/farm/coordinator.h"
#include "server/farm/malloc_tuning.h"
#include "server/store/results_store.h"
#include "server/store/sweep_plan.h"
#include "server/store/wal_checkpointer.h"
#include "worker/executor.h"
#include "worker/farm_worker.h"

namespace {

using namespace mmrl;
using mmrl::bench::Clock;
using mmrl::bench::Seconds;

struct Timing {
  double wall_s = 0;
  double cpu_s = 0;             // process CPU time over the same interval
  double writer_cpu_s = 0;      // the raw store's writer thread alone (CLOCK_THREAD_CPUTIME_ID)
  double checkpoint_cpu_s = 0;  // its checkpointer thread's
};

std::string dir;

std::string FreshDb(const std::string& name) {
  const std::string path = dir + "/" + name;
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  return path;
}

// With this process's provenance, as an executed run has (one row per run).
RunResult Synthetic(int64_t run_id, int trials, int modules) {
  RunResult r;
  r.run_id = run_id;
  r.provenance.process = runner::ThisProcess();
  r.provenance.threads = 1;
  r.provenance.started_unix_ms = 1797555723456;
  r.provenance.finished_unix_ms = 1797555724456;
  r.provenance.duration_s = 1;
  r.trials.resize(static_cast<size_t>(trials));
  for (int t = 0; t < trials; ++t) {
    TrialMetrics& m = r.trials[static_cast<size_t>(t)];
    m.trial = t + 1;
    m.steps = (t * 7) % 100;
    m.reward = 10.0 - m.steps;
    m.terminated = m.steps < 100;
    m.condition = t % 4;
    for (int k = 0; k < modules; ++k) {
      m.responsibility.push_back(0.25 + 1e-3 * k);
      m.likelihood.push_back(0.5 / (k + 1));
    }
  }
  return r;
}

// Flat Q without modules, else MMRL with `modules` (the coordinator accepts
// module rows only from a modular run with that many modules).
std::string SweepJson(const std::string& name, int runs, int trials, int modules = 0) {
  const std::string agent =
      modules == 0 ? R"({"agent":"flat-q"})"
                   : absl::StrCat(R"({"agent":"mmrl","set":{"modules":)", modules, "}}");
  return absl::StrCat(R"({"name":")", name, R"(","studies":[{"experiment":"hunting","agents":[)",
                      agent, R"(],"seeds":)", runs, R"(,"trials":)", trials, "}]}");
}

std::unique_ptr<grpc::ClientContext> Ctx() {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  return ctx;
}

constexpr int kRuns = 100, kTrials = 10000;  // 1 M trial rows

// A configuration of its own per run: a store holds one run per configuration
// and seed (runs.identity), so runs planned with one text would be one run.
std::string SeedConfig(int seed) { return absl::StrCat(R"({"seed":")", seed, R"("})"); }

// Baseline: the raw store writer, 10 runs (100 000 rows) per transaction.
Timing RawIngest(int modules) {
  Timing raw;
  {
    const std::string path = FreshDb("ingest_raw.db");
    auto s = store::ResultsStore::Open(path);
    // As the coordinator's writer: checkpoints on a thread of their own.
    auto checkpointer = store::WalCheckpointer::Start(path);
    (*s)->DelegateCheckpoints(checkpointer->get());
    std::vector<store::PlannedRun> plans;
    for (int i = 0; i < kRuns; ++i) {
      plans.push_back({absl::StrCat("r", i), "hunting", "flat-q", static_cast<uint64_t>(i + 1),
                       kTrials, SeedConfig(i + 1)});
    }
    auto recorded = store::RecordPlan(**s, "raw", "{}", plans);
    std::vector<RunResult> results;
    for (const store::RunRow& row : recorded->rows)
      results.push_back(Synthetic(row.run_id, kTrials, modules));
    const auto start = Clock::now();
    const double cpu = ProcessCpuSeconds();
    const double writer = ThreadCpuSeconds();
    for (size_t i = 0; i < results.size(); i += 10) {
      if (!(*s)->CommitRuns(std::span(results).subspan(i, 10)).ok()) std::abort();
    }
    raw = {Seconds(start), ProcessCpuSeconds() - cpu, ThreadCpuSeconds() - writer,
           (*checkpointer)->cpu_seconds()};
    s->reset();  // before the checkpointer it delegates to
  }
  return raw;
}

// End to end: loopback TCP gRPC -> coordinator -> writer thread -> SQLite.
Timing EndToEndIngest(int modules) {
  Timing e2e;
  {
    static const farm::SteadyClock clock;
    farm::CoordinatorOptions o;
    o.db_path = FreshDb("ingest_e2e.db");
    o.scheduler.lease_ms = 600000;
    // One client leases all kRuns runs at once (the bench's only worker).
    o.scheduler.leases_per_thread = kRuns;
    o.scheduler.max_leases_per_worker = kRuns;
    auto c = farm::Coordinator::Open(o, &clock);
    const int port = *(*c)->Start();
    auto channel =
        grpc::CreateChannel(absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials());
    auto client = v1::FarmClient::NewStub(channel);
    auto worker = v1::FarmWorker::NewStub(channel);
    v1::SubmitSweepRequest submit;
    submit.set_sweep_json(SweepJson("ingest", kRuns, kTrials, modules));
    v1::SubmitSweepResponse submitted;
    if (!client->SubmitSweep(Ctx().get(), submit, &submitted).ok()) std::abort();
    v1::RegisterRequest reg;
    reg.set_threads(1);
    for (const auto& f : farm::TrialScalarFields()) reg.add_trial_scalar_fields(f);
    for (const auto& f : farm::TrialModuleFields()) reg.add_trial_module_fields(f);
    for (const auto& f : farm::TrialEpochFields()) reg.add_trial_epoch_fields(f);
    farm::EncodeBuild(*runner::ThisProcess(), reg.mutable_build());
    v1::RegisterResponse registered;
    if (!worker->Register(Ctx().get(), reg, &registered).ok()) std::abort();
    v1::LeaseRunsRequest lease;
    lease.set_worker_id(registered.worker_id());
    lease.set_max_runs(kRuns);
    v1::LeaseRunsResponse leased;
    if (!worker->LeaseRuns(Ctx().get(), lease, &leased).ok()) std::abort();
    std::vector<RunResult> results;
    for (const v1::Lease& l : leased.leases())
      results.push_back(Synthetic(l.run_id(), kTrials, modules));

    // Ten groups of ten runs, one stream and one CompleteRun per group, sent
    // by two concurrent clients (like two workers) so that streaming one
    // group overlaps committing another.
    auto send_group = [&](int g) {
      v1::StreamMetricsResponse streamed;
      auto ctx = Ctx();
      auto writer = worker->StreamMetrics(ctx.get(), &streamed);
      v1::CompleteRunRequest complete;
      complete.set_worker_id(registered.worker_id());
      for (int i = g; i < g + 10; ++i) {
        const v1::Lease& l = leased.leases(i);
        for (int b = 0; b < kTrials; b += 8192) {
          v1::MetricsBatch msg;
          msg.set_worker_id(registered.worker_id());
          v1::RunMetrics* m = msg.add_runs();
          m->set_run_id(l.run_id());
          m->set_epoch(l.epoch());
          farm::EncodeTrials(std::span(results[static_cast<size_t>(i)].trials)
                                 .subspan(static_cast<size_t>(b),
                                          static_cast<size_t>(std::min(8192, kTrials - b))),
                             m);
          writer->Write(msg);
        }
        v1::RunRef* ref = complete.add_runs();
        ref->set_run_id(l.run_id());
        ref->set_epoch(l.epoch());
        const RunProvenance& p = results[static_cast<size_t>(i)].provenance;
        ref->set_started_unix_ms(p.started_unix_ms);
        ref->set_finished_unix_ms(p.finished_unix_ms);
        ref->set_duration_s(p.duration_s);
      }
      writer->WritesDone();
      if (!writer->Finish().ok()) std::abort();
      v1::CompleteRunResponse acks;
      if (!worker->CompleteRun(Ctx().get(), complete, &acks).ok()) std::abort();
      for (const v1::RunAck& a : acks.acks()) {
        if (!a.ok()) {
          std::fprintf(stderr, "not committed: %s\n", a.error().c_str());
          std::abort();
        }
      }
    };
    const auto start = Clock::now();
    const double cpu = ProcessCpuSeconds();
    std::thread second([&] {
      for (int g = 10; g < kRuns; g += 20) send_group(g);
    });
    for (int g = 0; g < kRuns; g += 20) send_group(g);
    second.join();
    e2e = {Seconds(start), ProcessCpuSeconds() - cpu};
    (*c)->Shutdown();
  }
  return e2e;
}

// The provenance row's cost per run: `runs` 1-trial runs committed one per
// transaction (the dearest case: the row is the largest part of such a run),
// with and without provenance, alternating, best of 5 each.
void BenchProvenance() {
  constexpr int kSmallRuns = 2000;
  double best[2] = {1e9, 1e9};
  for (int round = 0; round < 5; ++round) {
    for (int with = 0; with < 2; ++with) {
      const std::string path = FreshDb(absl::StrCat("provenance_", with, ".db"));
      auto s = store::ResultsStore::Open(path);
      std::vector<store::PlannedRun> plans;
      for (int i = 0; i < kSmallRuns; ++i) {
        plans.push_back({absl::StrCat("r", i), "hunting", "flat-q", static_cast<uint64_t>(i + 1), 1,
                         SeedConfig(i + 1)});
      }
      auto recorded = store::RecordPlan(**s, "p", "{}", plans);
      std::vector<RunResult> results;
      for (const store::RunRow& row : recorded->rows) {
        results.push_back(Synthetic(row.run_id, 1, 0));
        if (with == 0) results.back().provenance = RunProvenance();
      }
      const auto start = Clock::now();
      for (const RunResult& r : results) {
        if (!(*s)->CommitRuns(std::span(&r, 1)).ok()) std::abort();
      }
      best[with] = std::min(best[with], Seconds(start));
    }
  }
  const double per_run[2] = {1e6 * best[0] / kSmallRuns, 1e6 * best[1] / kSmallRuns};
  std::printf(
      "provenance: CommitRuns of a 1-trial run, one per transaction: %.1f us without the "
      "provenance row, %.1f us with it (+%.1f us per run, %.0f%%); fingerprint of this process "
      "%s computed in %.1f ms\n",
      per_run[0], per_run[1], per_run[1] - per_run[0], 100 * (per_run[1] / per_run[0] - 1),
      runner::NumericsFingerprint().c_str(), 1e3 * runner::NumericsFingerprintSeconds());
}

// `raw`, `e2e`: which halves to run (both for the ratio; one to profile it).
void BenchIngest(int modules, bool raw, bool e2e) {
  const double rows = static_cast<double>(kRuns) * kTrials;
  const Timing r = raw ? RawIngest(modules) : Timing{};
  const Timing e = e2e ? EndToEndIngest(modules) : Timing{};
  std::printf("ingest, %d module rows per trial:", modules);
  if (raw) {
    std::printf(" raw store %.0f rows/s (%.2f CPU-s: writer thread %.2f, checkpoints %.2f)",
                rows / r.wall_s, r.cpu_s, r.writer_cpu_s, r.checkpoint_cpu_s);
  }
  if (e2e) {
    std::printf("%s end to end (gRPC + writer) %.0f rows/s (%.2f CPU-s)", raw ? "," : "",
                rows / e.wall_s, e.cpu_s);
  }
  if (raw && e2e) std::printf(", ratio %.2f", r.wall_s / e.wall_s);
  std::printf("\n");
}

Timing TimeCli(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const auto start = Clock::now();
  const double cpu = ProcessCpuSeconds();
  const int rc = cli::Main(args, out, err);
  const Timing t{Seconds(start), ProcessCpuSeconds() - cpu};
  if (rc != 0) {
    std::fprintf(stderr, "mmrl %s failed: %s\n", args[0].c_str(), err.str().c_str());
    std::abort();
  }
  return t;
}

// Best of `repeats` alternating runs of each (fresh databases every time): on a
// shared machine the minimum is the least disturbed measurement.
void BenchPaper(const std::vector<std::string>& files, int repeats) {
  const std::string sweeps = std::string(MMRL_SOURCE_DIR) + "/sweeps/";
  Timing run_sweep{1e9, 1e9}, local{1e9, 1e9};
  std::string names;
  for (const std::string& f : files) absl::StrAppend(&names, names.empty() ? "" : " + ", f);
  for (int r = 0; r < repeats; ++r) {
    const std::string in_process = FreshDb("paper_run_sweep.db"), farm = FreshDb("paper_local.db");
    Timing a_sum, b_sum;
    for (const std::string& s : files) {
      const Timing a =
          TimeCli({"run-sweep", sweeps + s, "--db", in_process, "--threads", "2", "--quiet"});
      const Timing b = TimeCli({"local", sweeps + s, "--db", farm, "--workers", "2", "--quiet"});
      a_sum = {a_sum.wall_s + a.wall_s, a_sum.cpu_s + a.cpu_s};
      b_sum = {b_sum.wall_s + b.wall_s, b_sum.cpu_s + b.cpu_s};
    }
    run_sweep = {std::min(run_sweep.wall_s, a_sum.wall_s), std::min(run_sweep.cpu_s, a_sum.cpu_s)};
    local = {std::min(local.wall_s, b_sum.wall_s), std::min(local.cpu_s, b_sum.cpu_s)};
  }
  std::printf(
      "paper sweep (%s, best of %d): run-sweep --threads 2 %.2f s (%.2f CPU-s), "
      "local --workers 2 %.2f s (%.2f CPU-s), farm overhead %+.1f%% wall, %+.1f%% CPU\n",
      names.c_str(), repeats, run_sweep.wall_s, run_sweep.cpu_s, local.wall_s, local.cpu_s,
      100.0 * (local.wall_s / run_sweep.wall_s - 1.0),
      100.0 * (local.cpu_s / run_sweep.cpu_s - 1.0));
}

void BenchScheduling(bool default_lease_cap) {
  const int kTrivialRuns = 20000;
  static const farm::SteadyClock clock;
  farm::CoordinatorOptions o;
  o.db_path = FreshDb("scheduling.db");
  o.idle_retry_ms = 5;
  // 20 000 runs in one sweep: past the default --max-runs-per-sweep (10 000).
  o.max_runs_per_sweep = kTrivialRuns;
  o.max_queued_runs = kTrivialRuns;
  if (!default_lease_cap) {
    o.scheduler.leases_per_thread = 1024;
    o.scheduler.max_leases_per_worker = 1024;
  }
  auto c = farm::Coordinator::Open(o, &clock);
  const int port = *(*c)->Start();
  auto channel =
      grpc::CreateChannel(absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials());
  auto client = v1::FarmClient::NewStub(channel);
  v1::SubmitSweepRequest submit;
  submit.set_sweep_json(SweepJson("trivial", kTrivialRuns, 1));
  v1::SubmitSweepResponse submitted;
  const auto submit_start = Clock::now();
  if (!client->SubmitSweep(Ctx().get(), submit, &submitted).ok()) std::abort();
  const double submit_s = Seconds(submit_start);
  std::atomic<bool> stop{false};
  const auto start = Clock::now();
  std::vector<std::thread> workers;
  for (int w = 0; w < 2; ++w) {
    workers.emplace_back([&] {
      worker::FarmWorkerOptions wo;
      wo.threads = 1;
      wo.max_leased = 1024;
      wo.stop = &stop;
      // Its own channel: like a separate worker process.
      auto ch =
          grpc::CreateChannel(absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials());
      if (!worker::RunFarmWorker(ch, wo).ok()) std::abort();
    });
  }
  while (!(*c)->Idle()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const double run_s = Seconds(start);
  stop = true;
  for (auto& t : workers) t.join();
  std::printf(
      "scheduling%s: %d trivial runs in %.2f s = %.0f runs/s through one coordinator "
      "(submit + expansion + persistence: %.2f s = %.0f runs/s; %lld transactions)\n",
      default_lease_cap ? " (default lease cap, 2 per thread)" : "", kTrivialRuns, run_s,
      kTrivialRuns / run_s, submit_s, kTrivialRuns / submit_s,
      static_cast<long long>((*c)->transactions()));
  (*c)->Shutdown();
}

}  // namespace

int main(int argc, char** argv) {
  // As mmrl-coordinator, mmrl-worker and `mmrl local` do (for every baseline too).
  farm::TuneMallocForBulkBuffers();
  std::vector<std::string> which;
  dir = std::filesystem::temp_directory_path().string();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--dir" && i + 1 < argc) {
      dir = argv[++i];
    } else {
      which.push_back(a);
    }
  }
  if (which.empty()) which = {"ingest", "scheduling", "paper"};
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);  // the databases go there
  if (ec || !std::filesystem::is_directory(dir)) {
    std::fprintf(stderr, "farm_bench: --dir %s is not a directory we can create: %s\n", dir.c_str(),
                 ec.message().c_str());
    return 2;
  }
  for (const std::string& w : which) {
    if (w == "ingest" || w == "ingest-raw" || w == "ingest-e2e") {
      BenchIngest(0, w != "ingest-e2e", w != "ingest-raw");
      BenchIngest(4, w != "ingest-e2e", w != "ingest-raw");
    } else if (w == "provenance") {
      BenchProvenance();
    } else if (w == "scheduling") {
      BenchScheduling(/*default_lease_cap=*/false);
      BenchScheduling(/*default_lease_cap=*/true);
    } else if (w == "paper") {
      BenchPaper({"figure2.json", "figure3.json"}, 3);
    } else if (w == "paper-all") {
      BenchPaper({"figure2.json", "figure3.json", "figure4-6.json", "figure7.json", "figure8.json"},
                 2);
    } else {
      std::fprintf(
          stderr,
          "usage: farm_bench [ingest|ingest-raw|ingest-e2e|paper|paper-all|scheduling|provenance "
          "...] "
          "[--dir DIR]\n");
      return 2;
    }
  }
  return 0;
}
