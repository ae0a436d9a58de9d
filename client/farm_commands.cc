// submit, status, list, cancel, watch: the commands that talk to a coordinator.
#include "client/farm_commands.h"

#include <grpcpp/grpcpp.h>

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

namespace mmrl::cli {

// ---- mmrl submit ------------------------------------------------------------

int CmdSubmit(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {kCoordinatorFlag,
                                       kTokenFlag,
                                       kTlsFlag,
                                       {"wait", "", "wait until every run finished"},
                                       {"quiet", "", "no progress on stderr"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "submit", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl submit SWEEP.json --coordinator HOST:PORT [--wait]\n\nSubmits a sweep;"
           " the coordinator persists its runs before answering. Resubmitting the same sweep"
           " creates nothing.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "submit", "expected exactly one sweep file");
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
  v1::SubmitSweepResponse resp;
  grpc::Status s = remote->stub->SubmitSweep(remote->Context().get(), req, &resp);
  if (!s.ok()) return RpcError(err, "submit", s);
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
