#include "client/farm_commands.h"

#include <grpcpp/grpcpp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/args.h"
#include "client/cli.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/sweep.h"
#include "server/farm/auth.h"
#include "server/farm/channel.h"
#include "server/farm/coordinator.h"
#include "worker/farm_worker.h"

namespace mmrl::cli {
namespace {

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

const FlagSpec kCoordinatorFlag = {"coordinator", "HOST:PORT", "the coordinator's address"};
const FlagSpec kTokenFlag = {"token-file", "FILE", "shared token (else $MMRL_TOKEN_FILE)"};
const FlagSpec kTlsFlag = {"tls-ca", "FILE", "PEM CA bundle: connect with TLS"};

// A connection to a coordinator, from --coordinator, --token-file, --tls-ca.
struct Remote {
  std::unique_ptr<v1::FarmClient::Stub> stub;
  std::string token;

  std::unique_ptr<grpc::ClientContext> Context(int64_t timeout_ms = 30000) const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(timeout_ms));
    farm::AttachToken(ctx.get(), token);
    return ctx;
  }
};

absl::StatusOr<Remote> Connect(const ParsedArgs& args) {
  if (!args.Get("coordinator")) return absl::InvalidArgumentError("--coordinator is required");
  absl::StatusOr<std::optional<std::string>> token = farm::LoadToken(args.Get("token-file"));
  if (!token.ok()) return token.status();
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      farm::MakeChannel(*args.Get("coordinator"), args.Get("tls-ca").value_or(""));
  if (!channel.ok()) return channel.status();
  Remote r;
  r.stub = v1::FarmClient::NewStub(*channel);
  r.token = token->value_or("");
  return r;
}

bool Finished(const v1::SweepStatus& s) { return s.runs_pending() == 0 && s.runs_running() == 0; }

std::string StatusLine(const v1::SweepStatus& s) {
  return absl::StrFormat(
      "%-24s %6d/%d runs done, %d running, %d pending, %d failed, %d cancelled; %d/%d trials",
      s.name(), s.runs_done(), s.runs_total(), s.runs_running(), s.runs_pending(), s.runs_failed(),
      s.runs_cancelled(), s.trials_done(), s.trials_total());
}

// Polls a sweep until it has no pending or running run, printing a live
// progress line (runs done/total, trials/s, ETA, failures) on `err`.
grpc::Status WaitFor(const Remote& remote, const std::string& name, std::ostream& err, bool quiet,
                     v1::SweepStatus* last, int poll_ms = 100) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  int64_t first_trials = -1;
  auto last_print = start - std::chrono::seconds(10);
  for (;;) {
    v1::GetStatusRequest req;
    req.set_name(name);
    v1::GetStatusResponse resp;
    grpc::Status s = remote.stub->GetStatus(remote.Context().get(), req, &resp);
    if (!s.ok()) return s;
    if (resp.sweeps_size() != 1) return grpc::Status(grpc::StatusCode::INTERNAL, "no status");
    *last = resp.sweeps(0);
    const auto now = std::chrono::steady_clock::now();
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
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

absl::StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat("cannot read '", path, "'"));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Reads and validates a sweep file exactly as the coordinator will.
absl::StatusOr<std::string> LoadSweep(const std::string& path, std::string* name) {
  absl::StatusOr<std::string> text = ReadText(path);
  if (!text.ok()) return text.status();
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(*text);
  if (!sweep.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", sweep.status().message()));
  }
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
  if (!runs.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", runs.status().message()));
  }
  *name = sweep->name();
  return text;
}

// Final mean steps (the last fifth of the trials) per run key without its
// seed, mean +- sd over seeds, as `mmrl run-sweep` prints them; read from the
// database read-only.
void PrintFinalSteps(const std::string& db_path, const std::string& sweep, std::ostream& out) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return;
  }
  sqlite3_busy_timeout(db, 5000);
  sqlite3_stmt* stmt = nullptr;
  const char* sql =
      "SELECT r.run_key, CASE r.experiment WHEN 'hunting' THEN avg(t.steps) ELSE avg(t.reward) END "
      "FROM runs r JOIN sweeps s USING(sweep_id) "
      "JOIN trials t USING(run_id) WHERE s.name = ?1 AND r.status = 'done' "
      "AND t.trial > r.trials - max(1, r.trials / 5) GROUP BY r.run_id ORDER BY r.run_key";
  std::map<std::string, std::vector<double>> finals;
  if (sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr) == SQLITE_OK) {
    sqlite3_bind_text(stmt, 1, sweep.c_str(), -1, SQLITE_TRANSIENT);
    while (sqlite3_step(stmt) == SQLITE_ROW) {
      std::string key = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
      key = key.substr(0, key.rfind("/seed="));
      finals[key].push_back(sqlite3_column_double(stmt, 1));
    }
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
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

}  // namespace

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
  absl::StatusOr<std::string> text = LoadSweep(args->positional[0], &name);
  if (!text.ok()) return Usage(err, "submit", std::string(text.status().message()));
  absl::StatusOr<Remote> remote = Connect(*args);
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
  absl::StatusOr<Remote> remote = Connect(*args);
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
  absl::StatusOr<Remote> remote = Connect(*args);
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
  absl::StatusOr<Remote> remote = Connect(*args);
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
  absl::StatusOr<Remote> remote = Connect(*args);
  if (!remote.ok()) return Usage(err, "watch", std::string(remote.status().message()));
  v1::SweepStatus last;
  grpc::Status s = WaitFor(*remote, args->positional[0], err, false, &last);
  if (!s.ok()) return RpcError(err, "watch", s);
  out << StatusLine(last) << "\n";
  return kExitOk;
}

// ---- mmrl query ---------------------------------------------------------------

namespace {

std::string CsvField(const std::string& v) {
  if (v.find_first_of(",\"\n\r") == std::string::npos) return v;
  std::string quoted = "\"";
  for (char c : v) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string JsonString(const std::string& v) {
  std::string s = "\"";
  for (unsigned char c : v) {
    if (c == '"' || c == '\\') {
      s += '\\';
      s += static_cast<char>(c);
    } else if (c < 0x20) {
      s += absl::StrFormat("\\u%04x", c);
    } else {
      s += static_cast<char>(c);
    }
  }
  return s + "\"";
}

}  // namespace

int CmdQuery(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {{"db", "FILE", "results database (opened read-only)"},
                                       {"csv", "", "CSV with a header line"},
                                       {"json", "", "a JSON array of objects"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "query", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl query \"SELECT ...\" --db FILE [--csv|--json]\n\nRuns one read-only"
           " statement on a results database opened read-only (it never blocks the writer);"
           " anything that is not a query is refused.\nDefault output: tab-separated with a"
           " header line.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "query", "expected one SQL statement");
  if (!args->Get("db")) return Usage(err, "query", "--db is required");
  if (args->Has("csv") && args->Has("json"))
    return Usage(err, "query", "--csv or --json, not both");
  const std::string path = *args->Get("db");
  if (access(path.c_str(), R_OK) != 0) return Usage(err, "query", "cannot read '" + path + "'");
  sqlite3* db = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> closer(db, sqlite3_close);
  if (rc != SQLITE_OK)
    return Failure(err, "query", absl::StrCat("open ", path, ": ", sqlite3_errmsg(db)));
  sqlite3_busy_timeout(db, 5000);
  const std::string& sql = args->positional[0];
  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> stmt(raw, sqlite3_finalize);
  if (rc != SQLITE_OK) return Usage(err, "query", sqlite3_errmsg(db));
  if (raw == nullptr) return Usage(err, "query", "empty statement");
  for (const char* p = tail; p != nullptr && *p != '\0'; ++p) {
    if (!std::isspace(static_cast<unsigned char>(*p)) && *p != ';') {
      return Usage(err, "query", "exactly one statement, please");
    }
  }
  if (!sqlite3_stmt_readonly(raw) || sqlite3_column_count(raw) == 0) {
    return Usage(err, "query", "only queries (SELECT, WITH ... SELECT) are allowed");
  }
  const int cols = sqlite3_column_count(raw);
  const bool json = args->Has("json"), csv = args->Has("csv");
  auto header = [&] {
    for (int c = 0; c < cols; ++c) {
      const std::string name = sqlite3_column_name(raw, c);
      out << (c ? (csv ? "," : "\t") : "") << (csv ? CsvField(name) : name);
    }
    out << "\n";
  };
  if (json) {
    out << "[";
  } else {
    header();
  }
  bool first = true;
  while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
    if (json) out << (first ? "\n" : ",\n") << "{";
    first = false;
    for (int c = 0; c < cols; ++c) {
      const int type = sqlite3_column_type(raw, c);
      std::string v;
      if (type == SQLITE_INTEGER) {
        v = absl::StrCat(sqlite3_column_int64(raw, c));
      } else if (type == SQLITE_FLOAT) {
        v = absl::StrFormat("%.17g", sqlite3_column_double(raw, c));
      } else if (type != SQLITE_NULL) {
        const unsigned char* t = sqlite3_column_text(raw, c);
        v = t ? reinterpret_cast<const char*>(t) : "";
      }
      if (json) {
        out << (c ? "," : "") << JsonString(sqlite3_column_name(raw, c)) << ":"
            << (type == SQLITE_NULL                              ? "null"
                : type == SQLITE_INTEGER || type == SQLITE_FLOAT ? v
                                                                 : JsonString(v));
      } else {
        out << (c ? (csv ? "," : "\t") : "") << (csv ? CsvField(v) : v);
      }
    }
    if (json) out << "}";
    if (!json) out << "\n";
  }
  if (json) out << (first ? "]\n" : "\n]\n");
  if (rc != SQLITE_DONE) return Failure(err, "query", sqlite3_errmsg(db));
  return kExitOk;
}

// ---- mmrl local ---------------------------------------------------------------

int CmdLocal(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {
      {"db", "FILE", "results database (created if missing)"},
      {"workers", "N", "worker threads (one in-process worker), 1..256 (default: all cores)"},
      {"quiet", "", "no progress on stderr"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "local", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl local SWEEP.json --db FILE [--workers N]\n\nRuns a sweep on a"
           " coordinator and a worker of N threads inside this process (an in-process gRPC"
           " channel, no port), on the same code paths as mmrl-coordinator and mmrl-worker."
           "\nRe-running resumes; a changed sweep under the same name is refused.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "local", "expected exactly one sweep file");
  if (!args->Get("db")) return Usage(err, "local", "--db is required");
  int workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (args->Get("workers")) {
    absl::StatusOr<long long> v = ParseInt("workers", *args->Get("workers"), 1, 256);
    if (!v.ok()) return Usage(err, "local", std::string(v.status().message()));
    workers = static_cast<int>(*v);
  }
  std::string name;
  absl::StatusOr<std::string> text = LoadSweep(args->positional[0], &name);
  if (!text.ok()) return Usage(err, "local", std::string(text.status().message()));

  static const farm::SteadyClock clock;
  farm::CoordinatorOptions options;
  options.db_path = *args->Get("db");
  options.listen = "";  // in-process only
  options.idle_retry_ms = 10;
  absl::StatusOr<std::unique_ptr<farm::Coordinator>> coordinator =
      farm::Coordinator::Open(options, &clock);
  if (!coordinator.ok()) return Failure(err, "local", std::string(coordinator.status().message()));
  if (absl::StatusOr<int> port = (*coordinator)->Start(); !port.ok()) {
    return Failure(err, "local", std::string(port.status().message()));
  }
  std::shared_ptr<grpc::Channel> channel = (*coordinator)->InProcessChannel();
  Remote remote;
  remote.stub = v1::FarmClient::NewStub(channel);
  v1::SubmitSweepRequest req;
  req.set_sweep_json(*text);
  v1::SubmitSweepResponse resp;
  grpc::Status s = remote.stub->SubmitSweep(remote.Context().get(), req, &resp);
  if (!s.ok()) return RpcError(err, "local", s);
  out << absl::StrFormat("sweep %s: %d runs%s on %d local worker thread(s) -> %s\n", resp.name(),
                         resp.runs(), resp.created() ? "" : " (already submitted; resuming)",
                         workers, options.db_path);

  // One worker with an arena of N threads, holding two runs more than it
  // runs, so that reporting a finished run never leaves a thread idle.
  std::atomic<bool> stop{false};
  absl::Status worker_status;
  std::thread worker_thread([&] {
    worker::FarmWorkerOptions wo;
    wo.threads = workers;
    wo.max_leased = workers + 2;
    wo.name = "local";
    wo.stop = &stop;
    worker_status = worker::RunFarmWorker(channel, wo);
  });
  v1::SweepStatus last;
  s = WaitFor(remote, resp.name(), err, args->Has("quiet"), &last, /*poll_ms=*/5);
  stop.store(true);
  worker_thread.join();
  (*coordinator)->Shutdown();
  if (!s.ok()) return RpcError(err, "local", s);
  if (!worker_status.ok()) {
    return Failure(err, "local", absl::StrCat("worker: ", worker_status.message()));
  }
  out << StatusLine(last) << "\n";
  for (const std::string& f : last.failures()) out << "  failed: " << f << "\n";
  PrintFinalSteps(options.db_path, resp.name(), out);
  return last.runs_failed() > 0 ? kExitFailure : kExitOk;
}

}  // namespace mmrl::cli
