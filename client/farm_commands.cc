// submit, status, list, cancel, resume, retry, watch: the commands that talk
// to a coordinator (resume and retry also to a database, --db).
#include "client/farm_commands.h"

#include <grpcpp/grpcpp.h>

#include <filesystem>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/farm_commands_util.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/sweep.h"
#include "server/store/results_store.h"

namespace mmrl::cli {

// ---- mmrl submit ------------------------------------------------------------

int CmdSubmit(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag,
                                       kTokenFlag,
                                       kTlsFlag,
                                       {"wait", "", "wait until every run finished"},
                                       {"dry-run", "",
                                        "print the plan's difference against the stored sweep "
                                        "(runs to add, runs kept); change nothing"},
                                       {"quiet", "", "no progress on stderr"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "submit", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl submit SWEEP.json --coordinator HOST:PORT [--wait | --dry-run]\n\n"
           "Submits a sweep; the coordinator persists its runs before answering. Resubmitting"
           " the same sweep creates nothing; one with more seeds, grid values, agents or"
           " studies grows the stored sweep; any other change is refused, naming the field."
           " --dry-run prints the difference and changes nothing.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "submit", "expected exactly one sweep file");
  if (args->Has("dry-run") && args->Has("wait")) {
    return Usage(err, "submit", "--dry-run submits nothing to wait for: drop --wait");
  }
  std::string name;
  // The coordinator applies its own --max-runs-per-sweep; here only the flag's
  // largest value, so that a coordinator with a raised limit is not second-guessed.
  absl::StatusOr<std::string> text =
      LoadSweep(args->positional[0], &name, runner::kMaxRunsPerSweep);
  if (!text.ok()) return Usage(err, "submit", std::string(text.status().message()));
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, "submit", std::string(remote.status().message()));
  v1::SubmitSweepRequest req;
  req.set_sweep_json(*text);
  req.set_dry_run(args->Has("dry-run"));
  v1::SubmitSweepResponse resp;
  grpc::Status s = remote->stub->SubmitSweep(remote->Context().get(), req, &resp);
  if (!s.ok()) return RpcError(err, "submit", s);
  if (req.dry_run()) {
    out << resp.plan_text() << "dry run: nothing was submitted\n";
    return kExitOk;
  }
  out << absl::StrFormat("sweep %s (id %d): %d runs%s\n", resp.name(), resp.sweep_id(), resp.runs(),
                         resp.created() ? "" : " (already submitted; nothing new)");
  if (!args->Has("wait")) return kExitOk;
  v1::SweepStatus last;
  s = WaitFor(*remote, resp.name(), err, args->Has("quiet"), &last);
  if (!s.ok()) return RpcError(err, "submit", s);
  out << StatusLine(last) << "\n";
  for (const std::string& f : last.failures()) out << "  failed: " << f << "\n";
  return last.runs_failed() > 0 ? kExitFailure : kExitOk;
}

// ---- mmrl status / list / cancel / watch -----------------------------------------

int CmdStatus(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag, kTokenFlag, kTlsFlag};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "status", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl status [SWEEP] --coordinator HOST:PORT\n\noptions:\n" << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() > 1) return Usage(err, "status", "expected at most one sweep name");
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, "status", std::string(remote.status().message()));
  v1::GetStatusRequest req;
  if (!args->positional.empty()) req.set_name(args->positional[0]);
  v1::GetStatusResponse resp;
  grpc::Status s = remote->stub->GetStatus(remote->Context().get(), req, &resp);
  if (!s.ok()) return RpcError(err, "status", s);
  for (const v1::SweepStatus& sweep : resp.sweeps()) {
    out << StatusLine(sweep) << "\n";
    for (const std::string& f : sweep.failures()) out << "  failed: " << f << "\n";
  }
  out << absl::StrFormat("%d live worker(s), coordinator up %.0f s\n", resp.workers(),
                         resp.uptime_s());
  if (resp.has_degraded()) {
    out << DegradedLine(resp.degraded())
        << "\n  the store cannot write: no runs are leased until a write succeeds again\n";
  }
  return kExitOk;
}

int CmdList(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag, kTokenFlag, kTlsFlag};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "list", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl list --coordinator HOST:PORT\n\noptions:\n" << FlagHelp(flags);
    return kExitOk;
  }
  if (!args->positional.empty()) return Usage(err, "list", "unexpected argument");
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, "list", std::string(remote.status().message()));
  v1::ListSweepsResponse resp;
  grpc::Status s =
      remote->stub->ListSweeps(remote->Context().get(), v1::ListSweepsRequest(), &resp);
  if (!s.ok()) return RpcError(err, "list", s);
  for (const v1::SweepStatus& sweep : resp.sweeps()) out << StatusLine(sweep) << "\n";
  return kExitOk;
}

int CmdCancel(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag, kTokenFlag, kTlsFlag};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "cancel", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl cancel SWEEP --coordinator HOST:PORT\n\noptions:\n" << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "cancel", "expected one sweep name");
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, "cancel", std::string(remote.status().message()));
  v1::CancelSweepRequest req;
  req.set_name(args->positional[0]);
  v1::CancelSweepResponse resp;
  grpc::Status s = remote->stub->CancelSweep(remote->Context().get(), req, &resp);
  if (!s.ok()) return RpcError(err, "cancel", s);
  out << absl::StrFormat("sweep %s: %d run(s) cancelled\n", req.name(), resp.runs_cancelled());
  return kExitOk;
}

// mmrl resume / retry: through a coordinator, or on a results database
// (--db) that no coordinator holds.
namespace {

int Requeue(const std::string& command, const std::vector<std::string>& argv, std::ostream& out,
            std::ostream& err) {
  const bool retry = command == "retry";
  std::vector<FlagSpec> flags = {
      kCoordinatorFlag,
      kTokenFlag,
      kTlsFlag,
      {"db", "FILE", "a results database no coordinator holds (instead of --coordinator)"}};
  if (retry) flags.push_back({"failed", "", "only the failed runs (not the cancelled ones)"});
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, command, std::string(args.status().message()));
  if (args->help) {
    out << (retry ? "usage: mmrl retry SWEEP [--failed] (--coordinator HOST:PORT | --db FILE)\n\n"
                    "Queues the sweep's failed runs again, and its cancelled ones unless"
                    " --failed; each starts a new round (attempts 0) and its earlier attempts,"
                    " error and finish time are kept in the `retries` table. Done runs are kept."
                  : "usage: mmrl resume SWEEP (--coordinator HOST:PORT | --db FILE)\n\n"
                    "Re-opens a cancelled sweep: its cancelled runs are queued again (their"
                    " earlier state kept in the `retries` table), its done runs kept. A sweep"
                    " with no cancelled run is refused (exit 2); failed runs: `mmrl retry`.")
        << "\nWith --db, the runs are queued in the database; `mmrl local` or `mmrl run-sweep`"
           " on it runs them.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, command, "expected one sweep name");
  const std::string& name = args->positional[0];
  const bool failed_only = args->Has("failed");
  if (args->Get("db").has_value() == args->Get("coordinator").has_value()) {
    return Usage(err, command, "give one of --coordinator and --db");
  }
  int64_t queued = 0;
  if (args->Get("db")) {
    const std::string db_path = *args->Get("db");
    std::error_code ec;
    if (!std::filesystem::exists(db_path, ec)) {
      return Usage(err, command, absl::StrCat("no database ", db_path));
    }
    absl::StatusOr<std::unique_ptr<store::ResultsStore>> db = store::ResultsStore::Open(db_path);
    if (!db.ok()) return Failure(err, command, std::string(db.status().message()));
    absl::StatusOr<std::vector<store::RunRow>> rows = (*db)->RequeueRuns(
        name, retry ? store::ResultsStore::Requeue::kRetry : store::ResultsStore::Requeue::kResume,
        failed_only);
    if (!rows.ok()) {
      const bool usage =
          absl::IsNotFound(rows.status()) || absl::IsFailedPrecondition(rows.status());
      return usage ? Usage(err, command, std::string(rows.status().message()))
                   : Failure(err, command, std::string(rows.status().message()));
    }
    queued = static_cast<int64_t>(rows->size());
    out << absl::StrFormat(
        "sweep %s: %d run(s) queued again in %s; run them with `mmrl local SWEEP.json --db %s`\n",
        name, queued, db_path, db_path);
    return kExitOk;
  }
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, command, std::string(remote.status().message()));
  v1::RequeueResponse resp;
  grpc::Status s;
  if (retry) {
    v1::RetrySweepRequest req;
    req.set_name(name);
    req.set_failed_only(failed_only);
    s = remote->stub->RetrySweep(remote->Context().get(), req, &resp);
  } else {
    v1::ResumeSweepRequest req;
    req.set_name(name);
    s = remote->stub->ResumeSweep(remote->Context().get(), req, &resp);
  }
  if (!s.ok()) return RpcError(err, command, s);
  out << absl::StrFormat("sweep %s: %d run(s) queued again, %d done run(s) kept\n", name,
                         resp.runs_queued(), resp.runs_done());
  return kExitOk;
}

}  // namespace

int CmdResume(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  return Requeue("resume", argv, out, err);
}

int CmdRetry(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  return Requeue("retry", argv, out, err);
}

int CmdWatch(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag, kTokenFlag, kTlsFlag};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "watch", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl watch SWEEP --coordinator HOST:PORT\n\nA live progress line (runs"
           " done/total, trials/s, ETA, failures) until the sweep has finished.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "watch", "expected one sweep name");
  absl::StatusOr<Remote> remote = Connect(*args, err);
  if (!remote.ok()) return Usage(err, "watch", std::string(remote.status().message()));
  v1::SweepStatus last;
  grpc::Status s = WaitFor(*remote, args->positional[0], err, false, &last);
  if (!s.ok()) return RpcError(err, "watch", s);
  out << StatusLine(last) << "\n";
  return kExitOk;
}

}  // namespace mmrl::cli
