#include "client/farm_commands_util.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "base/exit_codes.h"
#include "claims/adaptive.h"
#include "client/farm_commands.h"
#include "runner/sweep.h"
#include "runner/sweep_growth.h"
#include "server/farm/channel.h"
#include "server/store/results_reader.h"
#include "server/store/sweep_plan.h"

namespace mmrl::cli {

int Usage(std::ostream& err, const std::string& command, const std::string& message) {
  err << "mmrl " << command << ": " << message << "\ntry 'mmrl " << command << " --help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& command, const std::string& message) {
  err << "mmrl " << command << ": " << message << "\n";
  return kExitFailure;
}

// A coordinator's answer: refusals of the request itself are bad usage (2),
// anything else a failure (1).
int RpcError(std::ostream& err, const std::string& command, const grpc::Status& s) {
  const bool usage = s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
                     s.error_code() == grpc::StatusCode::FAILED_PRECONDITION ||
                     s.error_code() == grpc::StatusCode::NOT_FOUND;
  err << "mmrl " << command << ": " << s.error_message() << " ("
      << absl::StatusCodeToString(static_cast<absl::StatusCode>(s.error_code())) << ")\n";
  return usage ? kExitUsage : kExitFailure;
}

absl::StatusOr<Remote> Connect(const ParsedArgs& args, std::ostream& err) {
  if (!args.Get("coordinator")) return absl::InvalidArgumentError("--coordinator is required");
  absl::StatusOr<std::optional<std::string>> token = farm::LoadToken(args.Get("token-file"), err);
  if (!token.ok()) return token.status();
  farm::WarnIfPlaintextToken(token->value_or(""), args.Get("tls-ca").has_value(),
                             *args.Get("coordinator"), "mmrl", err);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      farm::MakeChannel(*args.Get("coordinator"), args.Get("tls-ca").value_or(""));
  if (!channel.ok()) return channel.status();
  Remote r;
  r.stub = v1::FarmClient::NewStub(*channel);
  r.token = token->value_or("");
  return r;
}

bool Finished(const v1::SweepStatus& s) {
  return s.runs_pending() == 0 && s.runs_running() == 0 && !s.deciding();
}

std::string StatusLine(const v1::SweepStatus& s) {
  std::string line = absl::StrFormat(
      "%-24s %6d/%d runs done, %d running, %d pending, %d failed, %d cancelled; %d/%d trials%s",
      s.name(), s.runs_done(), s.runs_total(), s.runs_running(), s.runs_pending(), s.runs_failed(),
      s.runs_cancelled(), s.trials_done(), s.trials_total(),
      s.deciding() ? "; deciding its claims" : "");
  // Its claims as last decided (every planned run done), one line each.
  if (s.claims_size() > 0) {
    std::string claims =
        claims::ClaimLines(std::vector<v1::ClaimState>(s.claims().begin(), s.claims().end()));
    claims.pop_back();  // the last newline: the caller ends the line
    absl::StrAppend(&line, "\n", claims);
  }
  return line;
}

std::string DegradedLine(const v1::Degraded& d) {
  const absl::Time since = absl::FromUnixMillis(d.since_unix_ms());
  return absl::StrFormat("degraded since %s (%.0f s): %s",
                         absl::FormatTime("%Y-%m-%d %H:%M:%S UTC", since, absl::UTCTimeZone()),
                         absl::ToDoubleSeconds(absl::Now() - since), d.cause());
}

// Polls a sweep until it has no pending or running run, printing a live
// progress line (runs done/total, trials/s, ETA, failures) on `err`.
grpc::Status WaitFor(const Remote& remote, const std::string& name, std::ostream& err, bool quiet,
                     v1::SweepStatus* last, int poll_ms, const std::atomic<bool>* abandon,
                     int64_t degraded_give_up_ms) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  int64_t first_trials = -1;
  auto last_print = start - std::chrono::seconds(10);
  bool degraded = false;  // as the last answer said, since degraded_seen
  auto degraded_seen = start;
  for (;;) {
    v1::GetStatusRequest req;
    req.set_name(name);
    v1::GetStatusResponse resp;
    grpc::Status s = remote.stub->GetStatus(remote.Context().get(), req, &resp);
    if (!s.ok()) return s;
    if (resp.sweeps_size() != 1) return grpc::Status(grpc::StatusCode::INTERNAL, "no status");
    *last = resp.sweeps(0);
    const auto now = std::chrono::steady_clock::now();
    // Reported whether quiet or not: nothing moves until it ends.
    if (resp.has_degraded() && !degraded) {
      degraded = true;
      degraded_seen = now;
      err << (tty ? "\n" : "") << "the coordinator is " << DegradedLine(resp.degraded())
          << "; no runs are leased until its store can write again (make room: it resumes by "
             "itself)"
          << (degraded_give_up_ms >= 0
                  ? absl::StrFormat("; giving up after %.0f s of this",
                                    static_cast<double>(degraded_give_up_ms) / 1000.0)
                  : std::string())
          << "\n";
    } else if (!resp.has_degraded() && degraded) {
      degraded = false;
      err << "the coordinator's store can write again; the sweep continues\n";
    }
    if (degraded && degraded_give_up_ms >= 0 &&
        now - degraded_seen >= std::chrono::milliseconds(degraded_give_up_ms)) {
      return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          absl::StrCat("the store cannot write (", DegradedLine(resp.degraded()),
                                       "); make room and run the same command again: it resumes"));
    }
    const double elapsed = std::chrono::duration<double>(now - start).count();
    if (first_trials < 0) first_trials = last->trials_done();
    const double rate = elapsed > 0 ? (last->trials_done() - first_trials) / elapsed : 0;
    const int64_t left = last->trials_total() - last->trials_done();
    const bool done = Finished(*last);
    if (!quiet && (done || now - last_print >= std::chrono::milliseconds(tty ? 200 : 5000))) {
      last_print = now;
      err << (tty ? "\r" : "")
          << absl::StrFormat("%s: %d/%d runs, %.0f trials/s, ETA %s, %d failed", name,
                             last->runs_done(), last->runs_total(), rate,
                             rate > 0 ? absl::StrFormat("%.1f s", left / rate) : "?",
                             last->runs_failed())
          << (tty && !done ? "" : "\n");
      err.flush();
    }
    if (done) return grpc::Status::OK;
    if (abandon != nullptr && abandon->load()) {
      if (!quiet && tty) err << "\n";
      return grpc::Status(grpc::StatusCode::ABORTED, "the worker exited before the sweep finished");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

absl::StatusOr<size_t> MaxRunsPerSweep(const ParsedArgs& args) {
  if (!args.Get("max-runs-per-sweep")) return runner::kDefaultMaxRunsPerSweep;
  absl::StatusOr<long long> v =
      ParseInt("max-runs-per-sweep", *args.Get("max-runs-per-sweep"), 1, runner::kMaxRunsPerSweep);
  if (!v.ok()) return v.status();
  return static_cast<size_t>(*v);
}

// Reads and validates a sweep file exactly as the coordinator will.
absl::StatusOr<std::string> LoadSweep(const std::string& path, std::string* name, size_t max_runs) {
  absl::StatusOr<std::string> text = runner::ReadSweepText(path);
  if (!text.ok()) return text.status();
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(*text);
  if (!sweep.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", sweep.status().message()));
  }
  if (absl::Status s = store::SweepPlan::Expand(*sweep, max_runs).status(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", s.message()));
  }
  *name = sweep->name();
  return text;
}

// Final mean steps (the last fifth of the trials) per run key without its
// seed, mean +- sd over seeds, as `mmrl run-sweep` prints them; read from the
// database read-only.
void PrintFinalSteps(const std::string& db_path, const std::string& sweep, std::ostream& out) {
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader =
      store::ResultsReader::Open(db_path);
  if (!reader.ok()) return;
  absl::StatusOr<std::vector<store::FinalWindowMean>> means = (*reader)->FinalWindowMeans(sweep);
  std::map<std::string, std::vector<double>> finals;
  if (means.ok()) {
    for (const store::FinalWindowMean& m : *means) {
      finals[m.run_key.substr(0, m.run_key.rfind("/seed="))].push_back(m.mean);
    }
  }
  if (finals.empty()) return;
  out << "final mean steps (hunting) or reward (pendulum) over the last fifth of the trials, over "
         "seeds:\n";
  for (const auto& [key, values] : finals) {
    double mean = 0, var = 0;
    for (double v : values) mean += v;
    mean /= static_cast<double>(values.size());
    for (double v : values) var += (v - mean) * (v - mean);
    const double sd =
        values.size() > 1 ? std::sqrt(var / static_cast<double>(values.size() - 1)) : 0.0;
    out << absl::StrFormat("  %-48s %8.3f +- %.3f (n=%d)\n", key, mean, sd, values.size());
  }
}

int DryRunOnStore(const std::string& command, const v1::Sweep& sweep, size_t max_runs,
                  const std::string& db_path, std::ostream& out, std::ostream& err) {
  std::optional<std::string> stored_spec;
  std::vector<std::pair<std::string, std::string>> runs;
  std::error_code ec;
  std::unique_ptr<store::ResultsReader> reader;  // the store, if there is one
  if (std::filesystem::exists(db_path, ec)) {
    absl::StatusOr<std::unique_ptr<store::ResultsReader>> opened =
        store::ResultsReader::Open(db_path);
    if (!opened.ok()) return Failure(err, command, std::string(opened.status().message()));
    reader = *std::move(opened);
    absl::StatusOr<std::optional<std::string>> spec = reader->SweepSpec(sweep.name());
    if (!spec.ok()) return Failure(err, command, std::string(spec.status().message()));
    stored_spec = *spec;
    if (stored_spec) {
      absl::StatusOr<std::vector<std::pair<std::string, std::string>>> rows =
          reader->SweepRuns(sweep.name());
      if (!rows.ok()) return Failure(err, command, std::string(rows.status().message()));
      runs = std::move(*rows);
    }
  }
  // As a resubmission is planned: adaptive studies keep the seeds the stored
  // sweep has planned (store::WithStoredPlannedSeeds).
  v1::Sweep planned = sweep;
  if (stored_spec) {
    if (absl::StatusOr<v1::Sweep> was = runner::ParseSweepJson(*stored_spec); was.ok()) {
      planned = runner::WithPlannedSeeds(*was, sweep);
    }
  }
  absl::StatusOr<store::SweepPlan> plan = store::SweepPlan::Expand(planned, max_runs);
  if (!plan.ok()) return Usage(err, command, std::string(plan.status().message()));
  // The added runs the store holds already (another sweep's, or `mmrl run`'s).
  absl::Status lookup;
  const store::StoredStatus stored_status =
      reader == nullptr ? store::StoredStatus()
                        : [&](const std::string& config) -> std::optional<std::string> {
    absl::StatusOr<std::optional<std::string>> status = reader->StoredRunStatus(config);
    if (!status.ok()) {
      lookup.Update(status.status());
      return std::nullopt;
    }
    return *status;
  };
  const store::PlanDiff diff = store::DiffPlan(*plan, stored_spec, runs, stored_status);
  if (!lookup.ok()) return Failure(err, command, std::string(lookup.message()));
  if (!diff.refused.empty()) return Usage(err, command, diff.refused);
  out << store::FormatPlanDiff(*plan, diff) << "dry run: nothing was written to " << db_path
      << "\n";
  return kExitOk;
}

}  // namespace mmrl::cli
