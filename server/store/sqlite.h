// Small RAII wrappers over the SQLite C API, used by the results store.
//
//   Db           owns a sqlite3* connection (closed in the destructor).
//   Stmt         owns a sqlite3_stmt*, prepared once and reused: bind, step,
//                reset, bind again. Never outlives the Db that prepared it.
//   ScopedReset  resets a Stmt when it leaves scope, so an early return never
//                leaves a statement half-stepped (holding a read snapshot).
//   Transaction  BEGIN IMMEDIATE in Begin(), COMMIT in Commit(), ROLLBACK in
//                the destructor if it was begun and not committed. Begun while
//                the connection is already in a transaction, it is a savepoint
//                (SAVEPOINT / RELEASE / ROLLBACK TO) inside that transaction.
//
// Every SQLite return code other than OK/ROW/DONE becomes an absl::Status that
// carries SQLite's own message (sqlite3_errmsg), the result code and the
// database file; SqliteCode() says which absl code a SQLite code maps to. The
// result code also travels as the status's payload (SqliteResultCode()), so
// that ClassifyWriteFailure() decides by the code, never by message text.
//
// Thread safety: none. A Db and its statements are used from one thread at a
// time (the connection is opened with SQLITE_OPEN_NOMUTEX).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

struct sqlite3;
struct sqlite3_stmt;

namespace mmrl::store {

// The absl code for a SQLite (extended) result code: BUSY/LOCKED/IOERR ->
// UNAVAILABLE, UNIQUE/PRIMARY KEY violations -> ALREADY_EXISTS, other
// constraint violations, NOTADB and CANTOPEN -> FAILED_PRECONDITION,
// CORRUPT -> DATA_LOSS, NOMEM/FULL -> RESOURCE_EXHAUSTED, PERM/READONLY/AUTH ->
// PERMISSION_DENIED, RANGE/MISMATCH/TOOBIG -> INVALID_ARGUMENT, anything else
// -> INTERNAL.
absl::StatusCode SqliteCode(int rc);

// "<context>: <sqlite3_errmsg> (sqlite code N) [db <file>]", with the code
// mapped by SqliteCode(). `db` may be null (then the message is sqlite3_errstr).
absl::Status SqliteError(sqlite3* db, int rc, std::string_view context);

// The SQLite (extended) result code behind a status made by this file (every
// error of Db, Stmt and Transaction), or nullopt for any other status.
std::optional<int> SqliteResultCode(const absl::Status& status);

// What a failed write says about its cause.
enum class WriteFailure {
  kNone,  // the status is OK
  // The write's own data: a constraint (UNIQUE, PRIMARY KEY, CHECK, NOT NULL,
  // a trigger's RAISE), a value too big or of the wrong type (SQLite's
  // CONSTRAINT, TOOBIG, MISMATCH, RANGE), or a refusal by the store's own
  // checks (a status that is not a SQLite error and not UNAVAILABLE).
  // Deterministic: the same write fails the same way again.
  kData,
  // The store cannot write at all, whatever is written: every other SQLite
  // primary code (FULL, IOERR*, READONLY, CANTOPEN, BUSY, LOCKED, NOMEM, PERM,
  // CORRUPT, NOTADB, ...). Nothing about this write.
  kStore,
  // Not attempted: UNAVAILABLE that is not a SQLite error (the writer is
  // stopping). Nothing about the write or the store.
  kNotRun,
};
// Classifies by SqliteResultCode()'s primary code (rc & 0xff).
WriteFailure ClassifyWriteFailure(const absl::Status& status);

class Stmt;

class Db {
 public:
  // Opens `path` with sqlite3_open_v2(flags | SQLITE_OPEN_NOMUTEX |
  // SQLITE_OPEN_EXRESCODE). On failure the message names the path.
  static absl::StatusOr<Db> Open(const std::string& path, int flags);
  // Opens `path` for reading only (SQLITE_OPEN_READONLY: never created or
  // written) and reads its schema, so that a file that cannot be read fails
  // here. A store in WAL mode needs its -shm file beside it, which SQLite
  // cannot create on read-only media (a read-only directory or mount): then,
  // when no -wal file holds changes that the database file lacks, it is
  // opened immutable (URI `file:PATH?immutable=1`: no -shm, no locks; right
  // only while nobody writes the file, which read-only media guarantees) and
  // *immutable (if given) is set. Otherwise FAILED_PRECONDITION says how to
  // read it: copy the file with its -wal to a writable directory. The
  // connection waits up to `busy_timeout_ms` for locks (a writer recovering
  // the WAL after a crash holds one briefly), also while it probes.
  // `force_immutable`
  // takes the immutable path without trying the first (what tests use to
  // check it where no read-only mount can be made).
  static absl::StatusOr<Db> OpenForReading(const std::string& path, bool* immutable = nullptr,
                                           bool force_immutable = false,
                                           int busy_timeout_ms = 5000);

  Db() = default;  // not open
  ~Db();
  Db(Db&& other) noexcept;
  Db& operator=(Db&& other) noexcept;
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  sqlite3* get() const { return db_; }
  const std::string& path() const { return path_; }

  // Runs one or more ';'-separated statements that return no rows of interest.
  absl::Status Exec(std::string_view sql);
  // Prepares one statement. `persistent` hints that it will be reused many
  // times (SQLITE_PREPARE_PERSISTENT).
  absl::StatusOr<Stmt> Prepare(std::string_view sql, bool persistent = true);
  // Runs a one-row, one-column query (e.g. a PRAGMA) and returns column 0.
  // NOT_FOUND if it returns no row.
  absl::StatusOr<int64_t> QueryInt64(std::string_view sql);
  absl::StatusOr<std::string> QueryText(std::string_view sql);

  int64_t LastInsertRowid() const;
  // Rows changed by the most recent INSERT/UPDATE/DELETE.
  int64_t Changes() const;
  // True when no transaction is open on this connection.
  bool InAutocommit() const;

  // SqliteError() for this connection (the message names the database file).
  absl::Status Error(int rc, std::string_view context) const;

 private:
  Db(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  void Close();

  sqlite3* db_ = nullptr;
  std::string path_;
};

class Stmt {
 public:
  Stmt() = default;  // empty; assign a prepared one
  ~Stmt();
  Stmt(Stmt&& other) noexcept;
  Stmt& operator=(Stmt&& other) noexcept;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  sqlite3_stmt* get() const { return stmt_; }

  // Parameters are 1-based, as in sqlite3_bind_*. Text is copied
  // (SQLITE_TRANSIENT). A NaN double is stored by SQLite as NULL.
  absl::Status Bind(int idx, int64_t value);
  absl::Status Bind(int idx, int value) { return Bind(idx, static_cast<int64_t>(value)); }
  absl::Status Bind(int idx, double value);
  absl::Status Bind(int idx, std::string_view value);
  absl::Status BindNull(int idx);

  // Steps once: true if a row is available, false when done.
  absl::StatusOr<bool> Step();
  // Steps to completion (a statement that returns no rows) and resets the
  // statement, also on error. Bindings are kept.
  absl::Status Run();
  // Makes the statement ready to run again; bindings are kept.
  void Reset();
  void ClearBindings();

  // Column getters for the current row (0-based, as in sqlite3_column_*).
  bool ColumnIsNull(int col) const;
  int64_t ColumnInt64(int col) const;
  double ColumnDouble(int col) const;
  std::string ColumnText(int col) const;  // "" for NULL

  // The SQL text, for messages.
  std::string_view sql() const;

 private:
  friend class Db;
  explicit Stmt(sqlite3_stmt* stmt) : stmt_(stmt) {}
  absl::Status BindResult(int rc, int idx);

  sqlite3_stmt* stmt_ = nullptr;
};

class ScopedReset {
 public:
  explicit ScopedReset(Stmt* stmt) : stmt_(stmt) {}
  ~ScopedReset() { stmt_->Reset(); }
  ScopedReset(const ScopedReset&) = delete;
  ScopedReset& operator=(const ScopedReset&) = delete;

 private:
  Stmt* stmt_;
};

class Transaction {
 public:
  enum class Mode {
    kDeferred,   // BEGIN: a read transaction until the first write
    kImmediate,  // BEGIN IMMEDIATE: takes the write lock now (waits busy_timeout)
  };

  explicit Transaction(Db* db) : db_(db) {}
  // Rolls back if Begin() succeeded and Commit() did not.
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  absl::Status Begin(Mode mode = Mode::kImmediate);
  absl::Status Commit();

 private:
  Db* db_;
  bool active_ = false;
  bool nested_ = false;  // a savepoint inside an enclosing transaction
};

}  // namespace mmrl::store
