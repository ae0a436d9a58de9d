#include "server/store/sqlite.h"

#include <sqlite3.h>

#include <climits>
#include <filesystem>
#include <system_error>

#include "absl/strings/cord.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/status_macros.h"

namespace mmrl::store {
namespace {

// Debian's Abseil is built with its own absl::string_view (not std's), so
// std::string_view has to be adapted before it goes into absl::StrCat.
absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }

// The payload that carries a status's SQLite result code (decimal text).
constexpr char kSqliteRcPayload[] = "type.mmrl/sqlite.result_code";

// A SQLite error code `rc` as a status: its code mapped by SqliteCode(), the
// result code itself as a payload.
absl::Status MakeSqliteStatus(int rc, std::string_view message) {
  absl::StatusCode code = SqliteCode(rc);
  if (code == absl::StatusCode::kOk) code = absl::StatusCode::kInternal;  // not an error code
  absl::Status status(code, Sv(message));
  status.SetPayload(kSqliteRcPayload, absl::Cord(absl::StrCat(rc)));
  return status;
}

}  // namespace

std::optional<int> SqliteResultCode(const absl::Status& status) {
  const auto payload = status.GetPayload(kSqliteRcPayload);  // absl::optional<absl::Cord>
  int rc = 0;
  if (!payload || !absl::SimpleAtoi(std::string(*payload), &rc)) return std::nullopt;
  return rc;
}

WriteFailure ClassifyWriteFailure(const absl::Status& status) {
  if (status.ok()) return WriteFailure::kNone;
  const std::optional<int> rc = SqliteResultCode(status);
  if (!rc) return absl::IsUnavailable(status) ? WriteFailure::kNotRun : WriteFailure::kData;
  switch (*rc & 0xff) {
    case SQLITE_CONSTRAINT:
    case SQLITE_TOOBIG:
    case SQLITE_MISMATCH:
    case SQLITE_RANGE:
      return WriteFailure::kData;
    default:
      return WriteFailure::kStore;
  }
}

absl::StatusCode SqliteCode(int rc) {
  switch (rc) {
    case SQLITE_CONSTRAINT_UNIQUE:
    case SQLITE_CONSTRAINT_PRIMARYKEY:
      return absl::StatusCode::kAlreadyExists;
    default:
      break;
  }
  switch (rc & 0xff) {
    case SQLITE_OK:
      return absl::StatusCode::kOk;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_IOERR:
    case SQLITE_PROTOCOL:
      return absl::StatusCode::kUnavailable;
    case SQLITE_CONSTRAINT:
    case SQLITE_NOTADB:
    case SQLITE_CANTOPEN:
    case SQLITE_SCHEMA:
      return absl::StatusCode::kFailedPrecondition;
    case SQLITE_CORRUPT:
      return absl::StatusCode::kDataLoss;
    case SQLITE_NOMEM:
    case SQLITE_FULL:
      return absl::StatusCode::kResourceExhausted;
    case SQLITE_PERM:
    case SQLITE_READONLY:
    case SQLITE_AUTH:
      return absl::StatusCode::kPermissionDenied;
    case SQLITE_RANGE:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
      return absl::StatusCode::kInvalidArgument;
    case SQLITE_INTERRUPT:
      return absl::StatusCode::kCancelled;
    case SQLITE_ABORT:
      return absl::StatusCode::kAborted;
    default:
      return absl::StatusCode::kInternal;
  }
}

absl::Status SqliteError(sqlite3* db, int rc, std::string_view context) {
  const char* message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  std::string text = absl::StrCat(Sv(context), ": ", message, " (sqlite code ", rc, ")");
  if (db != nullptr) {
    const char* file = sqlite3_db_filename(db, "main");
    if (file != nullptr && file[0] != '\0') absl::StrAppend(&text, " [db ", file, "]");
  }
  return MakeSqliteStatus(rc, text);
}

// ---- Db ---------------------------------------------------------------------

absl::StatusOr<Db> Db::Open(const std::string& path, int flags) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw,
                                 flags | SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_EXRESCODE, nullptr);
  if (rc != SQLITE_OK) {
    // Even on failure SQLite usually hands back a handle, which carries the
    // message and must be closed.
    std::string message = raw != nullptr ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    sqlite3_close_v2(raw);
    return MakeSqliteStatus(rc, absl::StrCat("cannot open SQLite database '", path, "': ", message,
                                             " (sqlite code ", rc, ")"));
  }
  return Db(raw, path);
}

namespace {

// `path` as a file: URI ("%" "?" "#" escaped, RFC 3986 as SQLite reads it).
std::string FileUri(const std::string& path) {
  std::string uri = "file:";
  for (const char c : path) {
    if (c == '%' || c == '?' || c == '#') {
      absl::StrAppend(&uri, absl::StrFormat("%%%02X", static_cast<unsigned char>(c)));
    } else {
      uri += c;
    }
  }
  return uri;
}

}  // namespace

absl::StatusOr<Db> Db::OpenForReading(const std::string& path, bool* immutable,
                                      bool force_immutable, int busy_timeout_ms) {
  if (immutable != nullptr) *immutable = false;
  constexpr std::string_view kProbe = "SELECT count(*) FROM sqlite_schema";
  absl::Status first;
  if (!force_immutable) {
    MMRL_ASSIGN_OR_RETURN(Db db, Open(path, SQLITE_OPEN_READONLY));
    if (const int rc = sqlite3_busy_timeout(db.get(), busy_timeout_ms); rc != SQLITE_OK) {
      return db.Error(rc, "set busy timeout");
    }
    first = db.QueryInt64(kProbe).status();
    if (first.ok()) return db;
    // CANTOPEN (no -shm could be made) or READONLY_* (a -shm that cannot be
    // written): the media are read-only. Anything else is the file's own.
    const int primary = SqliteResultCode(first).value_or(0) & 0xff;
    if (primary != SQLITE_CANTOPEN && primary != SQLITE_READONLY) return first;
  }
  std::error_code ec;
  const std::string wal = path + "-wal";
  if (std::filesystem::exists(wal, ec) && std::filesystem::file_size(wal, ec) > 0 && !ec) {
    return absl::FailedPreconditionError(absl::StrCat(
        "cannot read '", path, "' in place: it is in WAL mode on read-only media and its '", wal,
        "' holds changes the database file lacks (the writer did not checkpoint them); copy both "
        "files to a writable directory and read the copy, or checkpoint it where it can be "
        "written: sqlite3 '",
        path, "' 'PRAGMA wal_checkpoint(TRUNCATE)'",
        first.ok() ? "" : absl::StrCat(" (", first.message(), ")")));
  }
  MMRL_ASSIGN_OR_RETURN(
      Db db, Open(FileUri(path) + "?immutable=1", SQLITE_OPEN_READONLY | SQLITE_OPEN_URI));
  db.path_ = path;
  if (const int rc = sqlite3_busy_timeout(db.get(), busy_timeout_ms); rc != SQLITE_OK) {
    return db.Error(rc, "set busy timeout");
  }
  MMRL_RETURN_IF_ERROR(db.QueryInt64(kProbe).status());
  if (immutable != nullptr) *immutable = true;
  return db;
}

Db::~Db() { Close(); }

Db::Db(Db&& other) noexcept : db_(other.db_), path_(std::move(other.path_)) { other.db_ = nullptr; }

Db& Db::operator=(Db&& other) noexcept {
  if (this != &other) {
    Close();
    db_ = other.db_;
    path_ = std::move(other.path_);
    other.db_ = nullptr;
  }
  return *this;
}

void Db::Close() {
  // close_v2: if a statement were still alive the connection would become a
  // zombie closed with the last statement, rather than leak.
  if (db_ != nullptr) sqlite3_close_v2(db_);
  db_ = nullptr;
}

absl::Status Db::Error(int rc, std::string_view context) const {
  return SqliteError(db_, rc, context);
}

absl::Status Db::Exec(std::string_view sql) {
  const std::string text(sql);  // sqlite3_exec wants a NUL-terminated string
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return absl::OkStatus();
  std::string detail = message != nullptr ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  return MakeSqliteStatus(rc, absl::StrCat("sqlite '", path_, "': ", detail, " (sqlite code ", rc,
                                           ") in: ", Sv(sql.substr(0, 200))));
}

absl::StatusOr<Stmt> Db::Prepare(std::string_view sql, bool persistent) {
  if (sql.size() > static_cast<size_t>(INT_MAX)) {
    return absl::InvalidArgumentError("SQL statement too long");
  }
  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql.data(), static_cast<int>(sql.size()),
                                    persistent ? SQLITE_PREPARE_PERSISTENT : 0, &raw, &tail);
  if (rc != SQLITE_OK) {
    return Error(rc, absl::StrCat("prepare '", Sv(sql.substr(0, 200)), "'"));
  }
  Stmt stmt(raw);
  if (raw == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("no SQL statement in '", Sv(sql), "'"));
  }
  const std::string_view rest(tail, static_cast<size_t>(sql.data() + sql.size() - tail));
  if (rest.find_first_not_of(" \t\r\n;") != std::string_view::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat("Prepare takes one statement; trailing text '", Sv(rest), "'"));
  }
  return stmt;
}

absl::StatusOr<int64_t> Db::QueryInt64(std::string_view sql) {
  MMRL_ASSIGN_OR_RETURN(Stmt stmt, Prepare(sql, /*persistent=*/false));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("no row from '", Sv(sql), "'"));
  return stmt.ColumnInt64(0);
}

absl::StatusOr<std::string> Db::QueryText(std::string_view sql) {
  MMRL_ASSIGN_OR_RETURN(Stmt stmt, Prepare(sql, /*persistent=*/false));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("no row from '", Sv(sql), "'"));
  return stmt.ColumnText(0);
}

int64_t Db::LastInsertRowid() const { return sqlite3_last_insert_rowid(db_); }

int64_t Db::Changes() const { return sqlite3_changes64(db_); }

bool Db::InAutocommit() const { return sqlite3_get_autocommit(db_) != 0; }

// ---- Stmt -------------------------------------------------------------------

Stmt::~Stmt() { sqlite3_finalize(stmt_); }  // finalize(nullptr) is a no-op

Stmt::Stmt(Stmt&& other) noexcept : stmt_(other.stmt_) { other.stmt_ = nullptr; }

Stmt& Stmt::operator=(Stmt&& other) noexcept {
  if (this != &other) {
    sqlite3_finalize(stmt_);
    stmt_ = other.stmt_;
    other.stmt_ = nullptr;
  }
  return *this;
}

absl::Status Stmt::BindResult(int rc, int idx) {
  if (rc == SQLITE_OK) return absl::OkStatus();
  return SqliteError(sqlite3_db_handle(stmt_), rc,
                     absl::StrCat("bind parameter ", idx, " of '", Sv(sql()), "'"));
}

absl::Status Stmt::Bind(int idx, int64_t value) {
  return BindResult(sqlite3_bind_int64(stmt_, idx, value), idx);
}

absl::Status Stmt::Bind(int idx, double value) {
  return BindResult(sqlite3_bind_double(stmt_, idx, value), idx);
}

absl::Status Stmt::Bind(int idx, std::string_view value) {
  // A null data pointer would bind SQL NULL, not the empty string.
  const char* data = value.data() != nullptr ? value.data() : "";
  return BindResult(
      sqlite3_bind_text64(stmt_, idx, data, value.size(), SQLITE_TRANSIENT, SQLITE_UTF8), idx);
}

absl::Status Stmt::BindNull(int idx) { return BindResult(sqlite3_bind_null(stmt_, idx), idx); }

absl::StatusOr<bool> Stmt::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // The statement's text, cut: a multi-row INSERT runs to kilobytes.
  const std::string_view text = sql();
  return SqliteError(
      sqlite3_db_handle(stmt_), rc,
      absl::StrCat("step '", Sv(text.substr(0, 120)), text.size() > 120 ? "...'" : "'"));
}

absl::Status Stmt::Run() {
  ScopedReset reset(this);
  for (;;) {
    absl::StatusOr<bool> row = Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
  }
}

void Stmt::Reset() {
  // The return value repeats the error of the last Step(), already reported.
  sqlite3_reset(stmt_);
}

void Stmt::ClearBindings() { sqlite3_clear_bindings(stmt_); }

bool Stmt::ColumnIsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

int64_t Stmt::ColumnInt64(int col) const { return sqlite3_column_int64(stmt_, col); }

double Stmt::ColumnDouble(int col) const { return sqlite3_column_double(stmt_, col); }

std::string Stmt::ColumnText(int col) const {
  const unsigned char* text = sqlite3_column_text(stmt_, col);
  if (text == nullptr) return std::string();
  const int bytes = sqlite3_column_bytes(stmt_, col);
  return std::string(reinterpret_cast<const char*>(text), static_cast<size_t>(bytes));
}

std::string_view Stmt::sql() const {
  const char* text = stmt_ != nullptr ? sqlite3_sql(stmt_) : nullptr;
  return text != nullptr ? std::string_view(text) : std::string_view();
}

// ---- Transaction ------------------------------------------------------------

Transaction::~Transaction() {
  // If SQLite already rolled back on its own (e.g. after SQLITE_FULL), there
  // is no transaction left to roll back.
  if (active_ && !db_->InAutocommit()) {
    // Nothing useful can be done with a failed ROLLBACK in a destructor; the
    // connection reports it on its next use.
    (void)db_->Exec(nested_ ? "ROLLBACK TO mmrl_nested; RELEASE mmrl_nested" : "ROLLBACK");
  }
}

absl::Status Transaction::Begin(Mode mode) {
  if (active_) return absl::FailedPreconditionError("transaction already begun");
  // Inside an open transaction (a writer's batch), nest as a savepoint.
  nested_ = !db_->InAutocommit();
  absl::Status status = db_->Exec(nested_                    ? "SAVEPOINT mmrl_nested"
                                  : mode == Mode::kImmediate ? "BEGIN IMMEDIATE"
                                                             : "BEGIN");
  if (status.ok()) active_ = true;
  return status;
}

absl::Status Transaction::Commit() {
  if (!active_) return absl::FailedPreconditionError("commit without an active transaction");
  absl::Status status = db_->Exec(nested_ ? "RELEASE mmrl_nested" : "COMMIT");
  // On failure (e.g. SQLITE_BUSY) the transaction stays open: the destructor
  // rolls it back.
  if (status.ok()) active_ = false;
  return status;
}

}  // namespace mmrl::store
