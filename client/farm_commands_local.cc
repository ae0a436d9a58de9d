// mmrl local: a coordinator and a worker in this process, over an in-process
// channel, on the same code paths as mmrl-coordinator and mmrl-worker.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/cpu_time.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/farm_commands.h"
#include "client/farm_commands_util.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/provenance.h"
#include "runner/sweep.h"
#include "server/farm/clock.h"
#include "server/farm/coordinator.h"
#include "server/farm/malloc_tuning.h"
#include "worker/farm_worker.h"

namespace mmrl::cli {

// ---- mmrl local ---------------------------------------------------------------

namespace {

// `mmrl local`'s last line: where the process's CPU went, per thread: the
// runs (the worker's pool threads inside runner::ExecuteRun), the store's
// writer and its WAL checkpointer, and the rest (gRPC, encoding and checking
// the metrics, deciding claims, polling), each also as a share of the runs'.
// `mmrl run-sweep`'s cpu: line has no gRPC: the difference is the farm's cost.
std::string LocalCpuLine(double runs_s, int threads, double writer_s, double checkpoints_s,
                         double process_s, double wall_s) {
  const double rest_s = std::max(0.0, process_s - runs_s - writer_s - checkpoints_s);
  auto share = [runs_s](double s) { return runs_s > 0 ? 100 * s / runs_s : 0.0; };
  return absl::StrFormat(
      "cpu: runs %.3f s on %d thread(s); writer %.3f s, %.1f%% of the runs'; WAL checkpoints "
      "%.3f s; the rest of the farm (gRPC, metrics checks, claims, polling) %.3f s, %.1f%% of "
      "the runs'; process %.3f s, wall %.3f s",
      runs_s, threads, writer_s, share(writer_s), checkpoints_s, rest_s, share(rest_s), process_s,
      wall_s);
}

}  // namespace

int CmdLocal(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {
      {"db", "FILE", "results database (created if missing)"},
      {"workers", "N", "worker threads (one in-process worker), 1..256 (default: all cores)"},
      kMaxRunsPerSweepFlag,
      {"max-db-bytes", "B", "size limit of the database, as a full disk past it (default 0: none)"},
      {"degraded-wait-s", "S",
       "when the database cannot be written (a full disk), wait this long for room, then exit 1 "
       "(default 30)"},
      {"dry-run", "", "print the plan's difference against the stored sweep; write nothing"},
      {"quiet", "", "no progress on stderr"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "local", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl local SWEEP.json [SWEEP.json ...] --db FILE [--workers N]\n\nRuns"
           " sweeps on a coordinator and a worker of N threads inside this process (an in-process"
           " gRPC channel, no port), on the same code paths as mmrl-coordinator and mmrl-worker."
           "\nSeveral sweeps are submitted in the order given and run as one queue (a sweep's"
           " runs in its order; its later adaptive batches queue behind the others' runs), so"
           " that no core idles between them; each sweep's summary is printed as it finishes,"
           " in that order, and the cpu: line covers them all. Every file is read, checked and"
           " planned against the store before anything is written.\nRe-running resumes; a sweep "
           "with more seeds, grid "
           "values, agents or studies"
           " grows it; any other change under the same name is refused (--dry-run prints the"
           " difference and writes nothing). When the"
           " database cannot be written (a full disk) it waits --degraded-wait-s for room, then"
           " exits 1 with the cause.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.empty()) return Usage(err, "local", "expected one or more sweep files");
  if (!args->Get("db")) return Usage(err, "local", "--db is required");
  int workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (args->Get("workers")) {
    absl::StatusOr<long long> v = ParseInt("workers", *args->Get("workers"), 1, 256);
    if (!v.ok()) return Usage(err, "local", std::string(v.status().message()));
    workers = static_cast<int>(*v);
  }
  absl::StatusOr<size_t> max_runs = MaxRunsPerSweep(*args);
  if (!max_runs.ok()) return Usage(err, "local", std::string(max_runs.status().message()));
  int64_t max_db_bytes = 0;
  if (args->Get("max-db-bytes")) {
    absl::StatusOr<long long> v =
        ParseInt("max-db-bytes", *args->Get("max-db-bytes"), 0, 1LL << 50);
    if (!v.ok()) return Usage(err, "local", std::string(v.status().message()));
    max_db_bytes = *v;
  }
  // A full disk does not end the embedded coordinator (it waits, degraded,
  // for room), but a script must not hang on it: 30 s lets a transient
  // shortage (a log rotated, a scratch file removed) pass and fails a disk
  // that stays full while the user can still read why.
  int64_t degraded_wait_ms = 30000;
  if (args->Get("degraded-wait-s")) {
    absl::StatusOr<long long> v =
        ParseInt("degraded-wait-s", *args->Get("degraded-wait-s"), 0, 7LL * 24 * 3600);
    if (!v.ok()) return Usage(err, "local", std::string(v.status().message()));
    degraded_wait_ms = *v * 1000;
  }
  // Every file read and validated before anything is written.
  std::vector<std::string> texts, names;
  for (const std::string& path : args->positional) {
    std::string name;
    absl::StatusOr<std::string> text = LoadSweep(path, &name, *max_runs);
    if (!text.ok()) return Usage(err, "local", std::string(text.status().message()));
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      return Usage(err, "local",
                   absl::StrCat(path, ": sweep '", name,
                                "' is named by an earlier file too; give each sweep once"));
    }
    texts.push_back(*std::move(text));
    names.push_back(std::move(name));
  }
  if (args->Has("dry-run")) {
    int code = kExitOk;
    for (const std::string& text : texts) {
      // LoadSweep validated it already: parsing again cannot fail but on a bug.
      absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(text);
      if (!sweep.ok()) return Usage(err, "local", std::string(sweep.status().message()));
      code = std::max(code, DryRunOnStore("local", *sweep, *max_runs, *args->Get("db"), out, err));
    }
    return code;
  }
  if (std::error_code ec; texts.size() > 1 && std::filesystem::exists(*args->Get("db"), ec)) {
    // A later sweep refused (a changed specification) must not leave the
    // earlier ones recorded or run: each is planned against the store first,
    // read-only, as --dry-run does; the refusal is printed as it would be.
    // (A database yet to be created refuses none.)
    std::ostringstream plans;
    for (const std::string& text : texts) {
      absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(text);
      if (!sweep.ok()) return Usage(err, "local", std::string(sweep.status().message()));
      if (const int code = DryRunOnStore("local", *sweep, *max_runs, *args->Get("db"), plans, err);
          code != kExitOk) {
        return code;
      }
    }
  }

  farm::TuneMallocForBulkBuffers();
  const double process_cpu_start = ProcessCpuSeconds();
  const auto wall_start = std::chrono::steady_clock::now();
  static const farm::SteadyClock clock;
  farm::CoordinatorOptions options;
  options.db_path = *args->Get("db");
  options.listen = "";        // in-process only
  options.idle_retry_ms = 2;  // in-process: an idle poll costs ~0.1 ms; the tail ends sooner
  // In-process only, its one worker its own: no client to bound, so no buffer budget
  // (runs of any length, as with run-sweep).
  options.scheduler.max_run_bytes = std::numeric_limits<int64_t>::max();
  options.scheduler.max_worker_bytes = std::numeric_limits<int64_t>::max();
  options.max_runs_per_sweep = *max_runs;
  // One client: the queue bound protects a shared coordinator, and here the
  // database's other unfinished sweeps must not refuse these.
  options.max_queued_runs = farm::kMaxQueuedRunsCap;
  options.max_db_bytes = max_db_bytes;
  options.decide_loaded_claims = false;  // its own sweeps' claims only (submitted below)
  absl::StatusOr<std::unique_ptr<farm::Coordinator>> coordinator =
      farm::Coordinator::Open(options, &clock);
  if (!coordinator.ok()) return Failure(err, "local", std::string(coordinator.status().message()));
  if (absl::StatusOr<int> port = (*coordinator)->Start(); !port.ok()) {
    return Failure(err, "local", std::string(port.status().message()));
  }
  std::shared_ptr<grpc::Channel> channel = (*coordinator)->InProcessChannel();
  Remote remote;
  remote.stub = v1::FarmClient::NewStub(channel);
  // A stored sweep bound to other numerics (the coordinator loaded every
  // stored sweep with its binding): refused before anything is submitted.
  for (const std::string& name : names) {
    if (const std::string refused =
            (*coordinator)->Fence(name, runner::ThisProcess().get(), "this mmrl");
        !refused.empty()) {
      (*coordinator)->Shutdown();
      return Usage(err, "local", refused);
    }
  }
  // One worker with an arena of N threads, holding N + 2 runs more than it
  // runs, so that reporting a finished run (stream, then wait for its commit)
  // never leaves a thread idle, even when runs are short.
  // The worker gives up after kWorkerGiveUpMs of failed calls: in-process the
  // coordinator never restarts, so that means it cannot work (its store
  // cannot be written, say). The wait ends when the worker does, for any reason.
  // It starts before the sweeps are submitted, so that the first sweep's runs
  // run while the others are planned and recorded (a sweep bound to other
  // numerics gets no lease: the scheduler's version fence).
  constexpr int64_t kWorkerGiveUpMs = 5000;
  std::atomic<bool> stop{false}, worker_exited{false};
  absl::Status worker_status;
  worker::FarmWorkerStats worker_stats;
  std::thread worker_thread([&] {
    worker::FarmWorkerOptions wo;
    wo.threads = workers;
    wo.max_leased = 2 * workers + 2;
    wo.name = "local";
    wo.give_up_after_ms = kWorkerGiveUpMs;
    wo.stop = &stop;
    worker_status = worker::RunFarmWorker(channel, wo, &worker_stats);
    worker_exited.store(true);
  });
  auto end_worker = [&] {
    stop.store(true);
    worker_thread.join();
  };

  for (const std::string& text : texts) {
    v1::SubmitSweepRequest req;
    req.set_sweep_json(text);
    v1::SubmitSweepResponse resp;
    const grpc::Status s = remote.stub->SubmitSweep(remote.Context().get(), req, &resp);
    if (!s.ok()) {
      end_worker();
      (*coordinator)->Shutdown();
      return RpcError(err, "local", s);
    }
    // A resumed sweep bound to other numerics: refused before any of its runs
    // starts (the coordinator refuses such a worker its leases).
    if (const std::string refused =
            (*coordinator)->Fence(resp.name(), runner::ThisProcess().get(), "this mmrl");
        !refused.empty()) {
      end_worker();
      (*coordinator)->Shutdown();
      return Usage(err, "local", refused);
    }
    out << absl::StrFormat("sweep %s: %d runs%s on %d local worker thread(s) -> %s\n", resp.name(),
                           resp.runs(), resp.created() ? "" : " (already submitted; resuming)",
                           workers, options.db_path);
  }

  // Each sweep in turn (they all run meanwhile): its summary as it ends.
  // Every 10 ms: the end is seen within 10 ms of the sweep's (the coordinator
  // decides its claims at once), where a 2 ms poll cost ~1% of a pendulum
  // sweep's CPU (figure7 at 10 seeds, the cpu: line's rest 0.33-0.37 s -> 0.24 s).
  grpc::Status s;
  bool failed_runs = false;
  for (const std::string& name : names) {
    v1::SweepStatus last;
    s = WaitFor(remote, name, err, args->Has("quiet"), &last, /*poll_ms=*/10, &worker_exited,
                degraded_wait_ms);
    if (!s.ok()) break;
    out << StatusLine(last) << "\n";
    for (const std::string& f : last.failures()) out << "  failed: " << f << "\n";
    PrintFinalSteps(options.db_path, name, out);
    failed_runs = failed_runs || last.runs_failed() > 0;
  }
  end_worker();
  (*coordinator)->Shutdown();  // with a deadline (2 s) for open calls
  if (!worker_status.ok()) {
    return Failure(err, "local", absl::StrCat("worker: ", worker_status.ToString()));
  }
  if (!s.ok()) return RpcError(err, "local", s);
  if (worker_stats.runs_completed + worker_stats.runs_failed > 0) {  // as run-sweep: when it ran
    out << LocalCpuLine(
               worker_stats.compute_s, workers, (*coordinator)->writer_cpu_seconds(),
               (*coordinator)->checkpoint_cpu_seconds(), ProcessCpuSeconds() - process_cpu_start,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count())
        << "\n";
  }
  return failed_runs ? kExitFailure : kExitOk;
}

}  // namespace mmrl::cli
