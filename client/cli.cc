#include "client/cli.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <ostream>
#include <set>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "base/cpu_time.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "base/status_macros.h"
#include "claims/adaptive.h"
#include "client/claims_command.h"
#include "client/compare_commands.h"
#include "client/farm_commands.h"
#include "client/report_command.h"
#include "core/hunting/optimum.h"
#include "core/pendulum/optimum.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/hunting_config.h"
#include "runner/pendulum_config.h"
#include "runner/provenance.h"
#include "runner/sweep.h"
#include "server/store/results_reader.h"
#include "server/store/results_store.h"
#include "server/store/sweep_plan.h"
#include "server/store/wal_checkpointer.h"
#include "worker/executor.h"

namespace mmrl::cli {
namespace {

constexpr const char* kUsage =
    R"(mmrl: the mmrl-farm command line (Doya et al. 2002, multiple model-based RL)

usage: mmrl COMMAND [options]

commands:
  run        run one run in-process and record it in a results database
  run-sweep  run every run of a sweep file in-process (TBB, N threads)
  optimum    print a task's optimum: hunting (Figure 2's dash-dotted line) or pendulum
  report     write the static HTML report of a results database
  claims     decide the claims that sweeps state, on a results database's finished runs
  local      run a sweep on an in-process coordinator and workers (the farm, no ports)
  submit     submit a sweep to a coordinator (--wait to wait for it)
  status     progress of one or all sweeps on a coordinator
  list       the sweeps a coordinator knows
  cancel     cancel the unfinished runs of a sweep
  resume     re-open a cancelled sweep: its cancelled runs queued again, done runs kept
  retry      queue a sweep's failed runs again (their earlier attempts and errors kept)
  watch      a live progress line for a sweep until it finishes
  query      run a read-only SQL query on a results database
  export     a tidy CSV or JSON-lines table of a database's runs or trials
  diff       two runs or two configurations side by side: configuration, provenance, final performance
  keys       every --set key with its type, default, unit and meaning
  help       show this text, or `mmrl help COMMAND` for a command's options
  --version  the build (commit, dirty flag, compiler, flags, libraries) and its numerics fingerprint

exit codes: 0 success, 1 the command failed, 2 bad usage (nothing was written)
)";

using Clock = std::chrono::steady_clock;

int Usage(std::ostream& err, const std::string& command, const std::string& message) {
  err << "mmrl" << (command.empty() ? "" : " " + command) << ": " << message << "\n"
      << "try 'mmrl " << (command.empty() ? "" : command + " ") << "--help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& command, const std::string& message) {
  err << "mmrl " << command << ": " << message << "\n";
  return kExitFailure;
}

// Mean steps (hunting) or reward (other experiments) over the last fifth of
// the trials (Figure 2's F_k is trials 4001-5000 of 5000).
// A run recorded as epochs (hunting only, its final window on whole epochs:
// runner/sweep.cc) sums the epochs inside the window: the same number.
double FinalMean(const std::string& experiment, const RunResult& result, int* first_trial) {
  const std::vector<TrialMetrics>& trials = result.trials;
  if (!result.epochs.empty()) {
    const int n = result.epochs.back().last_trial;
    *first_trial = n - std::max(1, n / 5) + 1;
    double sum = 0;
    int64_t count = 0;
    for (const TrialEpoch& e : result.epochs) {
      if (e.first_trial < *first_trial) continue;
      sum += experiment == "hunting" ? static_cast<double>(e.steps) : e.reward;
      count += experiment == "hunting" ? e.trials : e.reward_trials;
    }
    return sum / static_cast<double>(std::max<int64_t>(count, 1));
  }
  const size_t n = trials.size();
  const size_t tail = std::max<size_t>(1, n / 5);
  double sum = 0;
  for (size_t i = n - tail; i < n; ++i) {
    sum += experiment == "hunting" ? trials[i].steps : trials[i].reward;
  }
  *first_trial = static_cast<int>(n - tail + 1);
  return sum / static_cast<double>(tail);
}

// Progress on stderr: rewritten in place on a terminal, a line per 10% otherwise.
class Progress {
 public:
  Progress(std::ostream& err, std::string what, long long total)
      : err_(err),
        what_(std::move(what)),
        total_(total),
        tty_(isatty(STDERR_FILENO) != 0),
        start_(Clock::now()) {}

  void Update(long long done) {
    const int decile = total_ > 0 ? static_cast<int>(10 * done / total_) : 10;
    const auto now = Clock::now();
    if (tty_ ? (now - last_ < std::chrono::milliseconds(100) && done < total_)
             : (decile == last_decile_ && done < total_)) {
      return;
    }
    last_ = now;
    last_decile_ = decile;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double eta = done > 0 ? elapsed * static_cast<double>(total_ - done) / done : 0;
    err_ << (tty_ ? "\r" : "")
         << absl::StrFormat("%s: %lld/%lld (%.0f%%), %.1f s elapsed, ETA %.1f s", what_, done,
                            total_, total_ > 0 ? 100.0 * done / total_ : 100.0, elapsed, eta)
         << (tty_ ? (done >= total_ ? "\n" : "") : "\n");
    err_.flush();
  }

 private:
  std::ostream& err_;
  std::string what_;
  long long total_;
  bool tty_;
  Clock::time_point start_;
  Clock::time_point last_{};
  int last_decile_ = -1;
};

absl::Status ApplySets(const ParsedArgs& args, v1::RunSpec* spec) {
  auto it = args.flags.find("set");
  if (it == args.flags.end()) return absl::OkStatus();
  for (const std::string& kv : it->second) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) {
      return absl::InvalidArgumentError("--set needs key=value, got '" + kv + "'");
    }
    if (absl::Status s = runner::ApplyOverride(spec, kv.substr(0, eq), kv.substr(eq + 1));
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

// ---- mmrl run ---------------------------------------------------------------

const std::vector<FlagSpec> kRunFlags = {
    {"experiment", "NAME", "the experiment (below)"},
    {"agent", "NAME", "an agent of the experiment (below)"},
    {"seed", "N", "the run's seed, 0 <= N < 2^63"},
    {"trials", "T", "number of trials, >= 1"},
    {"db", "FILE", "results database (created if missing)"},
    {"set", "KEY=VALUE", "override a configuration field, e.g. eta_f=0.1", true},
    {"snapshot-trial", "T", "also snapshot the modules after trial T", true},
    {"trace-trial", "T", "record a per-step trace of trial T (pendulum)", true},
    {"quiet", "", "no progress on stderr"},
};

constexpr const char* kRunHelpTail = R"(
hunting (Section 4, Figures 2-3): the 7x7 torus with four hidden prey kinds;
  one trial ends at a catch or after max_steps; the run reports steps per trial.
  mmrl run --experiment hunting --agent mmrl --seed 1 --trials 5000 --db my.db \
      [--set eta_f=0.1 --set catch_rule=hunter_first] [--snapshot-trial 1000]
pendulum (Section 5, Figures 4-8): the swing-up with its {m, l} schedule; the
  run reports the reward (integral of eq 47's r) and the upright time per trial.
  mlqc's default is SPEC 5.8's B1; --set preset=b0|b2|paper is applied before
  the other --set keys and also picks the task's control_cost when unset
  (0.05; paper: 0.1). --trace-trial T records a per-step trace of trial T.
  mmrl run --experiment pendulum --agent mlqc --seed 1 --trials 100 --db my.db \
      [--set modules=4 --set preset=paper] [--trace-trial 100]

--set keys: `mmrl keys --experiment E --agent A` lists every key of an agent
with its type, default, unit and meaning (KEY or env.KEY / agent.KEY).
)";

// The resolved spec `mmrl run`'s flags describe; INVALID_ARGUMENT says which
// flag is wrong.
absl::StatusOr<v1::RunSpec> RunSpecOf(const ParsedArgs& args) {
  absl::StatusOr<v1::RunSpec> spec =
      runner::NewRunSpec(*args.Get("experiment"), *args.Get("agent"));
  if (!spec.ok()) return spec.status();
  MMRL_ASSIGN_OR_RETURN(const long long seed, ParseInt("seed", *args.Get("seed"), 0, INT64_MAX));
  MMRL_ASSIGN_OR_RETURN(const long long trials,
                        ParseInt("trials", *args.Get("trials"), 1, runner::kMaxTrialsPerRun));
  spec->set_seed(static_cast<uint64_t>(seed));
  spec->set_trials(static_cast<int>(trials));
  for (const char* flag : {"snapshot-trial", "trace-trial"}) {
    if (!args.Has(flag)) continue;
    for (const std::string& t : args.flags.at(flag)) {
      MMRL_ASSIGN_OR_RETURN(const long long v, ParseInt(flag, t, 1, trials));
      if (std::string(flag) == "snapshot-trial") {
        spec->add_snapshot_trials(static_cast<int>(v));
      } else {
        spec->add_trace_trials(static_cast<int>(v));
      }
    }
  }
  MMRL_RETURN_IF_ERROR(ApplySets(args, &*spec));
  MMRL_RETURN_IF_ERROR(runner::Resolve(&*spec));
  return spec;
}

// What `mmrl run` prints of a finished run: where it went and its final mean.
void PrintRunSummary(const v1::RunSpec& spec, int64_t run_id, const RunResult& result,
                     const std::string& db_path, std::ostream& out) {
  int first = 0;
  const double final_mean = FinalMean(spec.experiment(), result, &first);
  out << absl::StrFormat("run %d: %s/%s seed %d, %d trials -> %s\n", run_id, spec.experiment(),
                         spec.agent(), spec.seed(), spec.trials(), db_path);
  if (spec.experiment() == "hunting") {
    const double optimum =
        hunting::ComputeOptimum(runner::FromProto(spec.hunting())).expected_steps;
    out << absl::StrFormat("mean steps over trials %d-%d: %.3f (optimum %.4f)\n", first,
                           spec.trials(), final_mean, optimum);
  } else {
    out << absl::StrFormat("mean reward over trials %d-%d: %.3f\n", first, spec.trials(),
                           final_mean);
  }
}

int CmdRun(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kRunFlags);
  if (!args.ok()) return Usage(err, "run", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl run --experiment NAME --agent NAME --seed N --trials T"
           " --db FILE [--set KEY=VALUE ...]\n\nRuns one run in-process and records it (status"
           " 'done') with all its trials in one transaction.\n\noptions:\n"
        << FlagHelp(kRunFlags) << "\nexperiments and their agents:\n";
    for (const std::string& e : runner::KnownExperiments()) {
      out << "  " << e << ": " << absl::StrJoin(runner::KnownAgents(e), ", ") << "\n";
    }
    out << kRunHelpTail;
    return kExitOk;
  }
  if (!args->positional.empty())
    return Usage(err, "run", "unexpected argument '" + args->positional[0] + "'");
  for (const char* required : {"experiment", "agent", "seed", "trials", "db"}) {
    if (!args->Get(required))
      return Usage(err, "run", absl::StrCat("--", required, " is required"));
  }
  absl::StatusOr<v1::RunSpec> spec = RunSpecOf(*args);
  if (!spec.ok()) return Usage(err, "run", std::string(spec.status().message()));

  // The key a sweep would give this run: its --set keys and their resolved
  // values, so two runs with different overrides never share a key.
  std::set<std::string> set_keys;
  if (args->Has("set")) {
    for (const std::string& kv : args->flags.at("set")) set_keys.insert(kv.substr(0, kv.find('=')));
  }
  absl::StatusOr<std::string> run_key = runner::RunKey(*spec, set_keys);
  if (!run_key.ok()) return Usage(err, "run", std::string(run_key.status().message()));
  // Everything is valid: only now touch the database (so bad usage writes nothing).
  const std::string db_path = *args->Get("db");
  absl::StatusOr<std::unique_ptr<store::ResultsStore>> db = store::ResultsStore::Open(db_path);
  if (!db.ok()) return Failure(err, "run", std::string(db.status().message()));
  // One run per configuration and seed in a database (runs.identity): a
  // stored one is not run again.
  const std::string config_json = runner::ToJson(*spec);
  absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> stored =
      (*db)->FindRun(config_json);
  if (!stored.ok()) return Failure(err, "run", std::string(stored.status().message()));
  if (*stored && (*stored)->second == "done") {
    out << "run " << (*stored)->first << " in " << db_path
        << " has this configuration and seed already (done): nothing run (a database "
           "stores a run once)\n";
    return kExitOk;
  }
  if (*stored) {
    return Failure(err, "run",
                   absl::StrCat("run ", (*stored)->first, " in ", db_path,
                                " has this configuration and seed and is ", (*stored)->second,
                                " in a sweep: run that sweep (mmrl run-sweep, or the farm; "
                                "`mmrl retry` for a failed run), or use another database"));
  }

  Progress progress(err, "trials", spec->trials());
  const bool quiet = args->Has("quiet");
  absl::StatusOr<RunResult> result = runner::ExecuteRun(*spec, [&](int done) {
    if (!quiet) progress.Update(done);
  });
  if (!result.ok()) return Failure(err, "run", std::string(result.status().message()));

  store::PlannedRun plan;
  plan.experiment = spec->experiment();
  plan.agent = spec->agent();
  plan.seed = spec->seed();
  plan.trials = spec->trials();
  plan.config_json = config_json;
  plan.run_key = *std::move(run_key);
  absl::StatusOr<int64_t> run_id = (*db)->InsertCompletedRun(plan, *result);
  if (!run_id.ok()) return Failure(err, "run", std::string(run_id.status().message()));

  PrintRunSummary(*spec, *run_id, *result, db_path, out);
  return kExitOk;
}

// ---- mmrl run-sweep ---------------------------------------------------------

const std::vector<FlagSpec> kSweepFlags = {
    {"db", "FILE", "results database (created if missing)"},
    {"threads", "N", "worker threads, 1..256 (default: all cores)"},
    // As mmrl-coordinator's flag of that name (the default's why: runner/sweep.h).
    {"max-runs-per-sweep", "N", "runs the sweep may expand to, 1..1000000 (default 10000)"},
    {"dry-run", "", "print the plan's difference against the stored sweep; write nothing"},
    {"quiet", "", "no progress on stderr"},
};

// `mmrl run-sweep`'s last line: where the CPU time of its runs went, per
// thread (worker/executor.h BatchCpu): the runs, the writer and its share of
// the runs' CPU, the WAL checkpointer, deciding the claims (on this thread,
// after the runs); and the runs' wall time.
std::string CpuLine(const worker::BatchCpu& cpu, int threads, double checkpoints_s,
                    double claims_s) {
  return absl::StrFormat(
      "cpu: runs %.3f s on %d thread(s); writer %.3f s, %.1f%% of the runs' (storing %.3f s); "
      "WAL checkpoints %.3f s; claims %.3f s; wall of the runs %.3f s",
      cpu.compute_s, threads, cpu.writer_s,
      cpu.compute_s > 0 ? 100 * cpu.writer_s / cpu.compute_s : 0.0, cpu.sink_s, checkpoints_s,
      claims_s, cpu.wall_s);
}

// `mmrl run-sweep`'s summary of the runs it ran: per run key without its
// seed, the mean and sd of their final values, the runs in run id order (so
// the sums do not depend on the order in which they finished).
void PrintSweepSummary(const std::map<int64_t, double>& final_of,
                       std::map<int64_t, std::string>& key_of, std::ostream& out) {
  std::map<std::string, std::vector<double>> finals;
  for (const auto& [run_id, value] : final_of) {
    const std::string& key = key_of[run_id];
    finals[key.substr(0, key.rfind("/seed="))].push_back(value);
  }
  if (!finals.empty()) {
    out << "final mean steps (hunting) or reward (pendulum) over the last fifth of the trials, "
           "over the seeds run now:\n";
    for (const auto& [key, values] : finals) {
      double mean = 0, var = 0;
      for (double v : values) mean += v;
      mean /= values.size();
      for (double v : values) var += (v - mean) * (v - mean);
      const double sd = values.size() > 1 ? std::sqrt(var / (values.size() - 1)) : 0.0;
      out << absl::StrFormat("  %-48s %8.3f +- %.3f (n=%d)\n", key, mean, sd, values.size());
    }
  }
}

int CmdRunSweep(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kSweepFlags);
  if (!args.ok()) return Usage(err, "run-sweep", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl run-sweep SWEEP.json --db FILE [--threads N] [--dry-run]\n\nExpands a"
           " sweep file into runs, records the plan, then runs every run not yet done, in"
           " parallel.\nRe-running the same sweep on the same database resumes it; a sweep with"
           " more seeds, grid values, agents or studies grows it; any other change under the"
           " same name is refused. --dry-run prints what would be added and kept, and writes"
           " nothing.\nResults are identical for any thread count.\n\noptions:\n"
        << FlagHelp(kSweepFlags);
    return kExitOk;
  }
  if (args->positional.size() != 1)
    return Usage(err, "run-sweep", "expected exactly one sweep file");
  if (!args->Get("db")) return Usage(err, "run-sweep", "--db is required");
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (args->Get("threads")) {
    absl::StatusOr<long long> t = ParseInt("threads", *args->Get("threads"), 1, 256);
    if (!t.ok()) return Usage(err, "run-sweep", std::string(t.status().message()));
    threads = static_cast<int>(*t);
  }
  size_t max_runs = runner::kDefaultMaxRunsPerSweep;
  if (args->Get("max-runs-per-sweep")) {
    absl::StatusOr<long long> v = ParseInt("max-runs-per-sweep", *args->Get("max-runs-per-sweep"),
                                           1, runner::kMaxRunsPerSweep);
    if (!v.ok()) return Usage(err, "run-sweep", std::string(v.status().message()));
    max_runs = static_cast<size_t>(*v);
  }
  // The numerics fingerprint (runner/provenance.h, 10-30 ms) beside the
  // parse, the planning and the store's open, which wait on the disk: else
  // the first run computes it and the pool's other threads wait for it.
  std::jthread fingerprint;
  if (!args->Has("dry-run")) fingerprint = std::jthread([] { runner::ThisProcess(); });
  absl::StatusOr<v1::Sweep> sweep = runner::ReadSweepFile(args->positional[0]);
  if (!sweep.ok()) return Usage(err, "run-sweep", std::string(sweep.status().message()));
  absl::StatusOr<store::SweepPlan> plan = store::SweepPlan::Expand(*sweep, max_runs);
  if (!plan.ok())
    return Usage(err, "run-sweep",
                 args->positional[0] + ": " + std::string(plan.status().message()));

  const std::string db_path = *args->Get("db");
  if (args->Has("dry-run")) return DryRunOnStore("run-sweep", *sweep, max_runs, db_path, out, err);
  // Declared before the store, so that it outlives it (DelegateCheckpoints).
  std::unique_ptr<store::WalCheckpointer> checkpointer;
  absl::StatusOr<std::unique_ptr<store::ResultsStore>> db = store::ResultsStore::Open(db_path);
  if (!db.ok()) return Failure(err, "run-sweep", std::string(db.status().message()));
  // WAL checkpoints on a thread of their own, as the coordinator's; should
  // its connection not open, the writer checkpoints as SQLite does by default.
  if (absl::StatusOr<std::unique_ptr<store::WalCheckpointer>> c =
          store::WalCheckpointer::Start(db_path);
      c.ok()) {
    checkpointer = std::move(*c);
    (*db)->DelegateCheckpoints(checkpointer.get());
  }
  // Adaptive studies keep the seeds the stored sweep has planned.
  absl::StatusOr<v1::Sweep> resubmitted = store::WithStoredPlannedSeeds(**db, *sweep);
  if (!resubmitted.ok())
    return Failure(err, "run-sweep", std::string(resubmitted.status().message()));
  if (!google::protobuf::util::MessageDifferencer::Equals(*resubmitted, *sweep)) {
    plan = store::SweepPlan::Expand(*resubmitted, max_runs);
    if (!plan.ok()) return Usage(err, "run-sweep", std::string(plan.status().message()));
  }

  const bool quiet = args->Has("quiet");
  long long failed = 0;
  // Summary of this invocation: final mean steps per run, by run id, so that
  // the sums below do not depend on the order in which the runs finished.
  std::map<int64_t, double> final_of;
  std::map<int64_t, std::string> key_of;
  worker::BatchCpu cpu;  // over every batch of this invocation
  // Kept over the claims decisions below: each reads and parses only the runs
  // done since the one before. The runs this invocation plans are put in
  // unparsed: their specs are at hand.
  claims::DecisionCache decisions;
  // Records `p` and runs what it has not done; its exit code, or -1 to go on.
  auto run_plan = [&](const store::SweepPlan& p) -> int {
    absl::StatusOr<store::RecordedPlan> recorded = store::RecordPlan(**db, p);
    if (!recorded.ok()) {
      // A changed sweep (FAILED_PRECONDITION) or a bad plan is bad usage.
      const bool usage = absl::IsFailedPrecondition(recorded.status()) ||
                         absl::IsInvalidArgument(recorded.status());
      return usage ? Usage(err, "run-sweep", std::string(recorded.status().message()))
                   : Failure(err, "run-sweep", std::string(recorded.status().message()));
    }
    // The version fence: a sweep whose first run was executed by a build of
    // other numerics is not resumed by this one (nothing is written).
    absl::StatusOr<std::optional<ProcessProvenance>> bound =
        (*db)->SweepBinding(recorded->sweep_id);
    if (!bound.ok()) return Failure(err, "run-sweep", std::string(bound.status().message()));
    if (*bound) {
      const std::string refused =
          runner::FenceRefusal(p.name(), (*bound)->fingerprint, runner::BuildText(&**bound),
                               runner::ThisProcess().get(), "this mmrl");
      if (!refused.empty()) return Usage(err, "run-sweep", refused);
    }
    const std::vector<store::RunRow>& all = recorded->rows;
    std::vector<worker::RunJob> jobs;
    for (size_t i : recorded->ToDo()) {
      const size_t k = recorded->plan_index[i];
      jobs.push_back({all[i].run_id, p.runs()[k].spec});
      if (!p.sweep().claims().empty())
        decisions.Prime(p.planned()[k].config_json, p.runs()[k].spec);
    }
    const size_t already = all.size() - jobs.size();
    out << absl::StrFormat("sweep %s: %d runs (%d already done, %d to run%s) on %d threads -> %s\n",
                           p.name(), all.size(), already, jobs.size(),
                           recorded->added > 0
                               ? absl::StrFormat("; %d added to the stored sweep", recorded->added)
                               : "",
                           threads, db_path);
    for (const store::RunRow& row : all) key_of[row.run_id] = row.plan.run_key;
    Progress progress(err, "runs", static_cast<long long>(jobs.size()));
    long long finished = 0;
    const absl::Status status = worker::ExecuteBatch(
        jobs, threads,
        [&](std::vector<worker::RunOutcome>& batch) {
          std::vector<RunResult> ok;
          for (worker::RunOutcome& o : batch) {
            if (o.result.ok()) {
              int first = 0;
              const std::string& key = key_of[o.run_id];
              final_of[o.run_id] = FinalMean(key.substr(0, key.find('/')), *o.result, &first);
              ok.push_back(std::move(*o.result));
            } else {
              ++failed;
              if (absl::Status s =
                      (*db)->FailRun(o.run_id, std::string(o.result.status().message()));
                  !s.ok())
                return s;
            }
          }
          if (absl::Status s = (*db)->CommitRuns(ok); !s.ok()) return s;
          // Back into the batch, to be freed on the pool's threads rather than
          // the writer's (worker/executor.h).
          size_t next = 0;
          for (worker::RunOutcome& o : batch) {
            if (o.result.ok()) *o.result = std::move(ok[next++]);
          }
          finished += static_cast<long long>(batch.size());
          if (!quiet) progress.Update(finished);
          return absl::OkStatus();
        },
        &cpu);
    if (!status.ok()) return Failure(err, "run-sweep", std::string(status.message()));
    // The batch's WAL back into the database file on the checkpointer's
    // thread while this one decides the claims, rather than at the close
    // after them (the same PASSIVE checkpoint and fsyncs, earlier).
    if (checkpointer) checkpointer->Request();
    return -1;
  };
  if (const int code = run_plan(*plan); code >= 0) return code;
  // Adaptive seeds: decide the claims on every planned run, add the batches
  // the undecided ones need, run them; until none is needed (claims/adaptive.h).
  std::vector<v1::ClaimState> claims;
  double claims_s = 0;  // this thread's CPU deciding them (reading the new runs' trials back)
  // One reader over the decisions: without a transaction of its own, it sees
  // every commit.
  std::unique_ptr<store::ResultsReader> reader;
  // `plan` is the sweep as grown so far (its spec and its expansion).
  while (!plan->sweep().claims().empty() && failed == 0) {
    const v1::Sweep& current = plan->sweep();
    const double deciding = ThreadCpuSeconds();
    if (reader == nullptr) {
      absl::StatusOr<std::unique_ptr<store::ResultsReader>> opened =
          store::ResultsReader::Open(db_path);
      if (!opened.ok()) return Failure(err, "run-sweep", std::string(opened.status().message()));
      reader = *std::move(opened);
    }
    absl::StatusOr<std::optional<claims::SweepClaims>> decided =
        claims::EvaluateSweepClaims(*reader, current.name(), &decisions);
    claims_s += ThreadCpuSeconds() - deciding;
    if (!decided.ok()) return Failure(err, "run-sweep", std::string(decided.status().message()));
    if (!*decided || (*decided)->runs_not_done > 0) break;
    claims = claims::ClaimStates(**decided);
    if (!claims::HasAdaptiveSeeds(current)) break;
    absl::StatusOr<std::optional<claims::SeedBatch>> batch =
        claims::NextSeedBatch(current, **decided, &plan->runs());
    if (!batch.ok()) return Failure(err, "run-sweep", std::string(batch.status().message()));
    if (!*batch) break;
    for (const std::string& line : (*batch)->lines)
      out << "claims undecided: adding " << line << "\n";
    absl::StatusOr<store::SweepPlan> grown =
        store::SweepPlan::Expand((*batch)->grown, max_runs, &*plan);
    if (!grown.ok()) return Failure(err, "run-sweep", std::string(grown.status().message()));
    if (const int code = run_plan(*grown); code >= 0) return code;
    plan = *std::move(grown);
  }
  PrintSweepSummary(final_of, key_of, out);
  if (!claims.empty()) out << "claims (family-wise):\n" << claims::ClaimLines(claims);
  if (cpu.wall_s > 0) {
    out << CpuLine(cpu, threads, checkpointer ? checkpointer->cpu_seconds() : 0.0, claims_s)
        << "\n";
  }
  if (failed > 0)
    return Failure(err, "run-sweep", absl::StrCat(failed, " run(s) failed; see runs.error"));
  return kExitOk;
}

// ---- mmrl optimum -----------------------------------------------------------

const std::vector<FlagSpec> kOptimumFlags = {
    {"experiment", "NAME", "hunting (default) or pendulum", false},
    {"agent", "NAME",
     "resolve the task as this agent's runs see it (an agent's preset may set task defaults, "
     "e.g. MLQC's b1 control_cost 0.05); default mmrl / mlqc",
     false},
    {"set", "KEY=VALUE", "a task or agent field, e.g. catch_rule=hunter_first, trial_time=40",
     true},
    {"tolerance", "X", "pendulum: refine the grid until J changes by less than X (default 0.01)",
     false},
};

constexpr const char* kOptimumHelp =
    R"(usage: mmrl optimum [--experiment hunting|pendulum] [--agent NAME] [--set KEY=VALUE ...]

hunting: the expected minimal number of steps per trial with the prey kind
known, by dynamic programming (exact).

pendulum: the best J per trial (the integral of eq 47's reward), the time to
upright (|wrap(th - pi)| < pi/4) and the time spent upright, over the task's
start distribution, for each parameter set the task uses ({m, l}, and {m2, l2}
when switch_trial > 0). Finite-horizon dynamic programming on a (th, w) grid,
refined until J changes by less than --tolerance; the J printed is that of the
grid's greedy policy simulated in the task's own integrator, a lower bound on
the true optimum (core/pendulum/optimum.h). Takes seconds to a minute.

options:
)";

int HuntingOptimum(const v1::RunSpec& spec, std::ostream& out, std::ostream& err) {
  const hunting::HuntingOptions env = runner::FromProto(spec.hunting());
  if (std::string e = env.Validate(); !e.empty()) return Usage(err, "optimum", e);
  const hunting::Optimum opt = hunting::ComputeOptimum(env);
  out << absl::StrFormat("expected minimal steps: %.4f", opt.expected_steps);
  for (int p = 0; p < hunting::kNumPreyKinds; ++p) {
    out << absl::StrFormat("  %s %.4f", hunting::kPreyNames[p], opt.per_kind[p]);
  }
  out << "\n";
  return kExitOk;
}

int PendulumOptimum(const v1::RunSpec& spec, double tolerance, std::ostream& out) {
  const pendulum::PendulumOptions env = runner::FromProto(spec.pendulum());
  const int conditions = env.switch_trial > 0 ? 2 : 1;
  for (int c = 0; c < conditions; ++c) {
    const pendulum::ConvergedOptimum opt = pendulum::SolveConverged(env, c, {}, tolerance);
    const pendulum::OptimumResult& r = opt.fine;
    out << absl::StrFormat(
        "{m=%g, l=%g}, %g s trials, R = %g, Tmax = %g: J %.4f  time to upright %.2f s  upright "
        "%.2f s (%.1f%%)%s\n",
        c == 0 ? env.m : env.m2, c == 0 ? env.l : env.l2, env.trial_time, env.R, env.t_max, r.j,
        r.time_to_upright, r.upright_time, 100 * r.upright_share,
        r.never_upright > 0 ? absl::StrFormat("; %d start(s) never upright", r.never_upright) : "");
    out << absl::StrFormat(
        "  grid %dx%d (w in +-%.3g), %d torques held %g s, %d starts; J changed %.2f%% on the last "
        "refinement (from %.4f): %s\n",
        r.grid.theta_nodes, r.grid.omega_nodes, r.grid.omega_max, r.grid.torque_levels,
        r.grid.hold_steps * env.dt, r.grid.starts, 100 * opt.relative_change, opt.coarse.j,
        opt.converged ? "converged" : "NOT converged");
  }
  return kExitOk;
}

int CmdOptimum(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kOptimumFlags);
  if (!args.ok()) return Usage(err, "optimum", std::string(args.status().message()));
  if (args->help) {
    out << kOptimumHelp << FlagHelp(kOptimumFlags);
    return kExitOk;
  }
  if (!args->positional.empty())
    return Usage(err, "optimum", "unexpected argument '" + args->positional[0] + "'");
  const std::string experiment = args->Get("experiment").value_or("hunting");
  if (experiment != "hunting" && experiment != "pendulum")
    return Usage(err, "optimum",
                 "--experiment must be hunting or pendulum, got '" + experiment + "'");
  const std::string agent = args->Get("agent").value_or(experiment == "hunting" ? "mmrl" : "mlqc");
  double tolerance = 0.01;
  if (std::optional<std::string> t = args->Get("tolerance")) {
    if (!absl::SimpleAtod(*t, &tolerance) || !(tolerance > 0) || tolerance >= 1)
      return Usage(err, "optimum", "--tolerance must be a number in (0, 1), got '" + *t + "'");
  }
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec(experiment, agent);
  if (!spec.ok()) return Usage(err, "optimum", std::string(spec.status().message()));
  if (absl::Status s = ApplySets(*args, &*spec); !s.ok())
    return Usage(err, "optimum", std::string(s.message()));
  if (spec->trials() == 0) spec->set_trials(1);  // the optimum is per trial
  if (absl::Status s = runner::Resolve(&*spec); !s.ok())
    return Usage(err, "optimum", std::string(s.message()));
  return experiment == "hunting" ? HuntingOptimum(*spec, out, err)
                                 : PendulumOptimum(*spec, tolerance, out);
}

}  // namespace

int Main(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  if (args.empty()) {
    err << kUsage;
    return kExitUsage;
  }
  const std::string& command = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (command == "--help" || command == "-h" || command == "help") {
    if (command == "help" && !rest.empty()) return Main({rest[0], "--help"}, out, err);
    out << kUsage;
    return kExitOk;
  }
  if (command == "--version" || command == "version") {
    out << runner::VersionText("mmrl");
    return kExitOk;
  }
  if (command == "run") return CmdRun(rest, out, err);
  if (command == "run-sweep") return CmdRunSweep(rest, out, err);
  if (command == "optimum") return CmdOptimum(rest, out, err);
  if (command == "report") return CmdReport(rest, out, err);
  if (command == "claims") return CmdClaims(rest, out, err);
  if (command == "local") return CmdLocal(rest, out, err);
  if (command == "submit") return CmdSubmit(rest, out, err);
  if (command == "status") return CmdStatus(rest, out, err);
  if (command == "list") return CmdList(rest, out, err);
  if (command == "cancel") return CmdCancel(rest, out, err);
  if (command == "resume") return CmdResume(rest, out, err);
  if (command == "retry") return CmdRetry(rest, out, err);
  if (command == "watch") return CmdWatch(rest, out, err);
  if (command == "query") return CmdQuery(rest, out, err);
  if (command == "export") return CmdExport(rest, out, err);
  if (command == "diff") return CmdDiff(rest, out, err);
  if (command == "keys") return CmdKeys(rest, out, err);
  return Usage(err, "", "unknown command '" + command + "'");
}

}  // namespace mmrl::cli
