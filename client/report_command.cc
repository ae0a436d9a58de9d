#include "client/report_command.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <ostream>

#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"

namespace mmrl::cli {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"db", "FILE", "results database to read (opened read-only)"},
    {"out", "FILE", "the HTML file to write (replaced if it exists)"},
    {"sweep", "NAME", "only this sweep's runs (default: every finished run)"},
    {"quiet", "", "no summary on stdout"},
    {"optimum-nodes", "N",
     "grid nodes per axis for the pendulum tasks' optimum drawn in Figures 7 and 8 "
     "(default 216; 0: not drawn; 16..1024)"},
};

int Usage(std::ostream& err, const std::string& message) {
  err << "mmrl report: " << message << "\ntry 'mmrl report --help'\n";
  return kExitUsage;
}

int Failure(std::ostream& err, const std::string& message) {
  err << "mmrl report: " << message << "\n";
  return kExitFailure;
}

}  // namespace

int CmdReport(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kFlags);
  if (!args.ok()) return Usage(err, std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl report --db FILE --out report.html [--sweep NAME]\n\nWrites one "
           "self-contained HTML file (no server, no network needed to open it): the scorecard of "
           "the paper's claims, Figures 2-8, robustness statistics across seeds and the "
           "sensitivity to swept parameters, computed from the database.\n\noptions:\n"
        << FlagHelp(kFlags);
    return kExitOk;
  }
  if (!args->positional.empty())
    return Usage(err, "unexpected argument '" + args->positional[0] + "'");
  if (!args->Get("db")) return Usage(err, "--db is required");
  if (!args->Get("out")) return Usage(err, "--out is required");
  const std::string db = *args->Get("db");
  const std::string path = *args->Get("out");
  if (path.empty()) return Usage(err, "--out must not be empty");
  std::optional<std::string> sweep;
  if (args->Get("sweep")) sweep = *args->Get("sweep");
  int optimum_nodes = 216;  // dashboard/pendulum_optimum.h: within 0.6% of converged
  if (std::optional<std::string> n = args->Get("optimum-nodes")) {
    absl::StatusOr<long long> v = ParseInt("--optimum-nodes", *n, 0, 1024);
    if (!v.ok()) return Usage(err, std::string(v.status().message()));
    if (*v != 0 && *v < 16) return Usage(err, "--optimum-nodes must be 0 or in 16..1024");
    optimum_nodes = static_cast<int>(*v);
  }

  const auto start = std::chrono::steady_clock::now();
  // A missing file would be created by a read-write open; read-only open fails.
  if (!std::filesystem::exists(db)) return Failure(err, "no database at '" + db + "'");
  // The optima Figures 7 and 8 need are solved (on threads of their own)
  // while the rest of the store is read.
  absl::StatusOr<dashboard::ReportData> data =
      dashboard::LoadReportData(db, sweep, optimum_nodes, dashboard::PrefetchOptima);
  if (!data.ok()) return Failure(err, std::string(data.status().message()));
  dashboard::ReportSummary summary;
  const std::string html = dashboard::RenderReport(*data, &summary);

  // Write next to the target, then rename: a reader never sees half a report.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    file << html;
    file.close();
    if (!file) {
      std::remove(tmp.c_str());
      return Failure(err, "cannot write '" + tmp + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return Failure(err, "cannot write '" + path + "': " + ec.message());
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!args->Has("quiet")) {
    out << absl::StrFormat(
        "report: %d runs in %d configurations, %d charts, scorecard %d held / %d did not hold / "
        "%d undecided / %d not run / %d not measurable -> %s (%.1f KB, %.2f s)\n",
        data->runs.size(), data->groups.size(), summary.charts, summary.held, summary.not_held,
        summary.undecided, summary.not_run, summary.not_measurable, path, html.size() / 1024.0,
        seconds);
  }
  return kExitOk;
}

}  // namespace mmrl::cli
