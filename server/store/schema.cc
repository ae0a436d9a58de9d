#include "server/store/schema.h"

#include <sqlite3.h>

#include <string_view>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "server/store/results_store.h"

namespace mmrl::store {
namespace {

// ---- Schema and migrations -------------------------------------------------
//
// kMigrations[i] takes the schema from version i to version i + 1. A database
// at version v gets steps v+1..kSchemaVersion applied in one transaction, and
// PRAGMA user_version set to kSchemaVersion in the same transaction. To change
// the schema: append a step, bump kSchemaVersion in results_store.h, and
// document it in README.md. Never edit a step that has shipped.

constexpr std::string_view kSchemaV1 = R"sql(
CREATE TABLE sweeps(
  sweep_id   INTEGER PRIMARY KEY,
  name       TEXT UNIQUE NOT NULL,
  spec       TEXT NOT NULL,  -- the sweep, JSON
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE runs(
  run_id      INTEGER PRIMARY KEY,
  sweep_id    INTEGER NULL REFERENCES sweeps(sweep_id),  -- NULL: a standalone `mmrl run`
  run_key     TEXT NOT NULL,
  experiment  TEXT NOT NULL,
  agent       TEXT NOT NULL,
  seed        INTEGER NOT NULL CHECK(seed >= 0),
  trials      INTEGER NOT NULL CHECK(trials >= 1),  -- requested
  config      TEXT NOT NULL,  -- resolved RunSpec, JSON
  status      TEXT NOT NULL
              CHECK(status IN ('pending', 'running', 'done', 'failed', 'cancelled')),
  error       TEXT,
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  finished_at TEXT,
  UNIQUE(sweep_id, run_key)
);
CREATE INDEX runs_by_sweep_status ON runs(sweep_id, status);

CREATE TABLE trials(
  run_id     INTEGER NOT NULL,
  trial      INTEGER NOT NULL,  -- 1-based
  steps      INTEGER NOT NULL,
  reward     REAL,              -- NULL if it was NaN
  terminated INTEGER NOT NULL CHECK(terminated IN (0, 1)),
  condition  INTEGER NOT NULL,
  PRIMARY KEY(run_id, trial),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;

CREATE TABLE module_trials(
  run_id         INTEGER NOT NULL,
  trial          INTEGER NOT NULL,
  module         INTEGER NOT NULL,  -- 0-based
  responsibility REAL,
  likelihood     REAL,              -- NULL when the agent reports none
  PRIMARY KEY(run_id, trial, module),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;

CREATE TABLE snapshots(
  run_id INTEGER NOT NULL,
  trial  INTEGER NOT NULL,
  module INTEGER NOT NULL,
  kind   TEXT NOT NULL,
  data   TEXT NOT NULL,  -- JSON array of numbers ("%.17g"), null for a non-finite value
  PRIMARY KEY(run_id, trial, module, kind),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
)sql";

// v2, the farm: per-run fencing epoch and count of expired leases.
constexpr std::string_view kSchemaV2 = R"sql(
ALTER TABLE runs ADD COLUMN lease_epoch INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
)sql";

// v3, the continuous experiments (pendulum). One self-contained step.
constexpr std::string_view kSchemaV3 = R"sql(
ALTER TABLE trials ADD COLUMN upright_time REAL;  -- pendulum: s with |wrap(th - pi)| < pi/4

-- Further named per-trial scalars (TrialMetrics::scalars), e.g. sigma.
CREATE TABLE trial_metrics(
  run_id INTEGER NOT NULL,
  trial  INTEGER NOT NULL,
  name   TEXT NOT NULL,
  value  REAL,  -- NULL if it was NaN
  PRIMARY KEY(run_id, trial, name),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;

-- Further named per-module scalars (TrialMetrics::module_scalars), e.g. a21.
CREATE TABLE module_metrics(
  run_id INTEGER NOT NULL,
  trial  INTEGER NOT NULL,
  module INTEGER NOT NULL,
  name   TEXT NOT NULL,
  value  REAL,
  PRIMARY KEY(run_id, trial, module, name),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;

-- Per-step traces of the trials a run was asked to trace.
CREATE TABLE traces(
  run_id  INTEGER NOT NULL,
  trial   INTEGER NOT NULL,
  columns TEXT NOT NULL,  -- JSON array of column names
  data    TEXT NOT NULL,  -- JSON array of numbers, the rows concatenated
  PRIMARY KEY(run_id, trial),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
)sql";

struct Migration {
  int to_version;
  std::string_view sql;
};

constexpr Migration kMigrations[] = {
    {1, kSchemaV1},
    {2, kSchemaV2},
    {3, kSchemaV3},
};

constexpr bool MigrationsAreComplete() {
  int expected = 1;
  for (const Migration& m : kMigrations) {
    if (m.to_version != expected++) return false;
  }
  return expected - 1 == kSchemaVersion;
}
static_assert(MigrationsAreComplete(), "kMigrations must hold steps 1..kSchemaVersion in order");

}  // namespace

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
// may have migrated the file since we looked.
absl::Status Migrate(Db& db, const SchemaState& before) {
  if (before.user_version == kSchemaVersion) return absl::OkStatus();
  Transaction txn(&db);
  MMRL_RETURN_IF_ERROR(txn.Begin(Transaction::Mode::kImmediate));
  MMRL_ASSIGN_OR_RETURN(const SchemaState state, ReadSchemaState(db));
  MMRL_RETURN_IF_ERROR(CheckSchemaState(state, db.path()));
  if (state.user_version == kSchemaVersion) return absl::OkStatus();  // rolls back a no-op
  for (const Migration& m : kMigrations) {
    if (m.to_version > state.user_version) MMRL_RETURN_IF_ERROR(db.Exec(m.sql));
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
