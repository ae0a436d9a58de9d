#include "server/store/schema.h"

#include <sqlite3.h>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "server/store/tables.h"

namespace mmrl::store {

absl::StatusOr<SchemaState> ReadSchemaState(Db& db) {
  SchemaState state;
  // The first statement that reads the file: a file that is not SQLite fails
  // here (already when the statement is prepared) with SQLITE_NOTADB.
  absl::StatusOr<int64_t> objects = db.QueryInt64("SELECT count(*) FROM sqlite_schema");
  if (!objects.ok()) {
    if ((sqlite3_errcode(db.get()) & 0xff) == SQLITE_NOTADB) {
      return absl::FailedPreconditionError(
          absl::StrCat("'", db.path(), "' is not an SQLite database (", sqlite3_errmsg(db.get()),
                       "); refusing to open it as a results store"));
    }
    return objects.status();
  }
  state.objects = *objects;
  MMRL_ASSIGN_OR_RETURN(state.user_version, db.QueryInt64("PRAGMA user_version"));
  return state;
}

absl::Status CheckSchemaState(const SchemaState& state, const std::string& path) {
  if (state.user_version > kSchemaVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("database ", path, " has schema version ", state.user_version,
                     ", newer than this mmrl-farm (", kSchemaVersion, "); upgrade mmrl-farm"));
  }
  if (state.user_version < 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("database ", path, " has an invalid schema version ", state.user_version));
  }
  if (state.user_version == 0 && state.objects > 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("database ", path, " already holds ", state.objects,
                     " schema objects but no mmrl-farm schema version (PRAGMA user_version "
                     "is 0); refusing to modify a database that is not an mmrl-farm store"));
  }
  return absl::OkStatus();
}

// Brings the schema from `before` (checked) to kSchemaVersion, in one
// transaction that re-reads the version under the write lock: another process
// may have migrated the file since we looked. The tables are declared in
// tables.h: a fresh file gets every table at kSchemaVersion, a database at
// version v >= 1 the steps v+1..kSchemaVersion generated from the declarations.
absl::Status Migrate(Db& db, const SchemaState& before) {
  if (before.user_version == kSchemaVersion) return absl::OkStatus();
  Transaction txn(&db);
  MMRL_RETURN_IF_ERROR(txn.Begin(Transaction::Mode::kImmediate));
  MMRL_ASSIGN_OR_RETURN(const SchemaState state, ReadSchemaState(db));
  MMRL_RETURN_IF_ERROR(CheckSchemaState(state, db.path()));
  if (state.user_version == kSchemaVersion) return absl::OkStatus();  // rolls back a no-op
  if (state.user_version == 0) {
    MMRL_RETURN_IF_ERROR(db.Exec(CreateSchemaSql()));
  } else {
    for (int v = static_cast<int>(state.user_version) + 1; v <= kSchemaVersion; ++v) {
      MMRL_RETURN_IF_ERROR(db.Exec(MigrationSql(v)));
    }
  }
  MMRL_RETURN_IF_ERROR(db.Exec(absl::StrCat("PRAGMA user_version = ", kSchemaVersion)));
  return txn.Commit();
}

absl::Status ConfigureConnection(Db& db) {
  MMRL_ASSIGN_OR_RETURN(const std::string mode, db.QueryText("PRAGMA journal_mode = WAL"));
  // An in-memory database (tests) has no WAL and no other readers.
  const bool in_memory = db.path() == ":memory:" || db.path().empty();
  if (mode != "wal" && !(in_memory && mode == "memory")) {
    return absl::FailedPreconditionError(
        absl::StrCat("database ", db.path(), " could not be put in WAL journal mode (it is in '",
                     mode, "' mode); readers would block the writer"));
  }
  MMRL_RETURN_IF_ERROR(db.Exec("PRAGMA synchronous = NORMAL"));
  // Statement journals and savepoint sub-journals (RunBatch) in memory rather
  // than in files under /var/tmp: they only matter until the transaction ends.
  MMRL_RETURN_IF_ERROR(db.Exec("PRAGMA temp_store = MEMORY"));
  // The schema's REFERENCES are kept by the store itself, not by SQLite: every
  // row that names a run is written in a transaction that checked the run
  // exists (CommitRuns' RunState) or has just inserted it (InsertCompletedRun,
  // EnsureSweep for runs -> sweeps), and nothing is ever deleted. SQLite's
  // per-row probe of the parent table cost ~20% of the bulk insert rate.
  // tests/server/results_store_test.cc checks PRAGMA foreign_key_check after sweeps,
  // standalone runs and commits.
  return db.Exec("PRAGMA foreign_keys = OFF");
}

}  // namespace mmrl::store
