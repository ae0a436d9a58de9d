// mmrl query: read-only SQL on a results database, for scripts.
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/farm_commands.h"
#include "client/farm_commands_util.h"
#include "server/store/sqlite.h"

namespace mmrl::cli {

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

// A TSV field, escaped as PostgreSQL's COPY text format does: backslash,
// tab, newline and carriage return become \\, \t, \n and \r.
std::string TsvField(const std::string& v) {
  if (v.find_first_of("\\\t\n\r") == std::string::npos) return v;
  std::string s;
  for (char c : v) {
    switch (c) {
      case '\\':
        s += "\\\\";
        break;
      case '\t':
        s += "\\t";
        break;
      case '\n':
        s += "\\n";
        break;
      case '\r':
        s += "\\r";
        break;
      default:
        s += c;
    }
  }
  return s;
}

// A REAL as JSON: 17 significant digits; inf, -inf and nan (which JSON cannot
// represent) as null.
std::string JsonNumber(double d) {
  return std::isfinite(d) ? absl::StrFormat("%.17g", d) : std::string("null");
}

// Bounds how long a query holds its read transaction. Under WAL, a reader's
// snapshot pins the WAL: a checkpoint cannot copy frames past the snapshot
// the oldest reader uses, and the WAL file is reset (restarted from its
// beginning) only when a writer finds every frame checkpointed and no reader
// using it ("checkpoint starvation", sqlite.org/wal.html). A long query over a
// database the coordinator is ingesting into thus let the WAL grow to 185 MB.
// A row limit would not bound that (a slow consumer of the output holds the
// transaction as long as a slow query does); only the time does. At the
// deadline the watchdog calls sqlite3_interrupt (thread-safe; the running or
// next sqlite3_step returns SQLITE_INTERRUPT and the statement is finalized,
// ending the transaction); if the command is still not done kGraceMs later
// (blocked writing its output to a reader that stopped reading), the process
// exits 1, which releases the transaction too.
class QueryDeadline {
 public:
  static constexpr int kGraceMs = 2000;

  QueryDeadline(sqlite3* db, int seconds)
      : thread_([this, db, seconds] {
          std::unique_lock<std::mutex> lock(mu_);
          if (cv_.wait_for(lock, std::chrono::seconds(seconds), [this] { return done_; })) return;
          expired_.store(true);
          sqlite3_interrupt(db);
          if (cv_.wait_for(lock, std::chrono::milliseconds(kGraceMs), [this] { return done_; }))
            return;
          std::fprintf(stderr,
                       "mmrl query: interrupted after %d s (--timeout), blocked writing output\n",
                       seconds);
          std::fflush(stderr);
          _exit(1);
        }) {}
  ~QueryDeadline() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  bool expired() const { return expired_.load(); }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::atomic<bool> expired_{false};
  std::thread thread_;  // last: starts once the members it uses exist
};

}  // namespace

int CmdQuery(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const std::vector<FlagSpec> flags = {{"db", "FILE", "results database (opened read-only)"},
                                       {"csv", "", "CSV with a header line"},
                                       {"json", "", "a JSON array of objects"},
                                       {"timeout", "S",
                                        "interrupt the query (exit 1) after S seconds, "
                                        "1..86400 (default 60)"}};
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, flags);
  if (!args.ok()) return Usage(err, "query", std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl query \"SELECT ...\" --db FILE [--csv|--json]\n\nRuns one read-only"
           " statement on a results database opened read-only (it never blocks the writer);"
           " anything that is not a query is refused.\nDefault output: tab-separated with a"
           " header line; backslash, tab, newline and carriage return escaped as \\\\, \\t, \\n"
           " and \\r (PostgreSQL's COPY text format). --json prints inf, -inf and nan as "
           "null.\nA query runs at most --timeout seconds (its read holds the WAL from being"
           " reset): past it, it is interrupted and exits 1.\n\noptions:\n"
        << FlagHelp(flags);
    return kExitOk;
  }
  if (args->positional.size() != 1) return Usage(err, "query", "expected one SQL statement");
  if (!args->Get("db")) return Usage(err, "query", "--db is required");
  if (args->Has("csv") && args->Has("json"))
    return Usage(err, "query", "--csv or --json, not both");
  // 60 s: over the paper's database (296 MB) the heaviest example query of
  // README takes ~4 s and printing all 1.8 M trial rows ~7 s; ten times that.
  int timeout_s = 60;
  if (args->Get("timeout")) {
    absl::StatusOr<long long> v = ParseInt("timeout", *args->Get("timeout"), 1, 86400);
    if (!v.ok()) return Usage(err, "query", std::string(v.status().message()));
    timeout_s = static_cast<int>(*v);
  }
  const std::string path = *args->Get("db");
  if (access(path.c_str(), R_OK) != 0) return Usage(err, "query", "cannot read '" + path + "'");
  // Read-only, and on read-only media immutable (store::Db::OpenForReading),
  // waiting up to 5 s for locks; the schema is read there, so that a file
  // that is not a database fails (exit 1) even for a statement that reads no
  // table.
  absl::StatusOr<store::Db> opened =
      store::Db::OpenForReading(path, nullptr, false, /*busy_timeout_ms=*/5000);
  if (!opened.ok()) return Failure(err, "query", std::string(opened.status().message()));
  sqlite3* db = opened->get();
  const std::string& sql = args->positional[0];
  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> stmt(raw, sqlite3_finalize);
  // SQLITE_ERROR is the statement's fault (syntax, no such table): bad usage.
  // Anything else (not a database, corrupt, I/O, busy) is the command failing.
  if (rc != SQLITE_OK) {
    const std::string message = absl::StrCat(path, ": ", sqlite3_errmsg(db));
    return (rc & 0xff) == SQLITE_ERROR ? Usage(err, "query", message)
                                       : Failure(err, "query", message);
  }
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
      out << (c ? (csv ? "," : "\t") : "") << (csv ? CsvField(name) : TsvField(name));
    }
    out << "\n";
  };
  if (json) {
    out << "[";
  } else {
    header();
  }
  bool first = true;
  // Destroyed (joined) before the statement and the connection.
  QueryDeadline deadline(db, timeout_s);
  while (!deadline.expired() && (rc = sqlite3_step(raw)) == SQLITE_ROW) {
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
            << (type == SQLITE_NULL      ? "null"
                : type == SQLITE_INTEGER ? v
                : type == SQLITE_FLOAT   ? JsonNumber(sqlite3_column_double(raw, c))
                                         : JsonString(v));
      } else {
        out << (c ? (csv ? "," : "\t") : "") << (csv ? CsvField(v) : TsvField(v));
      }
    }
    if (json) out << "}";
    if (!json) out << "\n";
  }
  if (deadline.expired() || rc == SQLITE_INTERRUPT) {
    return Failure(err, "query",
                   absl::StrCat("interrupted after ", timeout_s,
                                " s (--timeout): a query holds the database's WAL from being "
                                "reset while it runs; narrow it, or raise --timeout"));
  }
  if (json) out << (first ? "]\n" : "\n]\n");
  if (rc != SQLITE_DONE) return Failure(err, "query", sqlite3_errmsg(db));
  return kExitOk;
}

}  // namespace mmrl::cli
