#include "server/store/schema.h"

#include <sqlite3.h>

#include <iostream>
#include <map>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "base/fnv1a.h"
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
      if (v == 7) {
        MMRL_ASSIGN_OR_RETURN(const Collapsed c, CollapseRunsByIdentity(db));
        if (c.merged > 0 || c.kept_apart > 0) {
          // Once per database: what a user sees of the migration.
          std::cerr << "mmrl-farm: " << db.path() << " migrated to schema version 7: " << c.merged
                    << " duplicate run(s) of the same configuration and seed merged into the "
                       "run they repeat"
                    << (c.kept_apart > 0
                            ? absl::StrCat(", ", c.kept_apart,
                                           " kept apart (their trials differ: identity NULL)")
                            : "")
                    << "\n";
        }
      }
    }
  }
  MMRL_RETURN_IF_ERROR(db.Exec(absl::StrCat("PRAGMA user_version = ", kSchemaVersion)));
  return txn.Commit();
}

std::string RunIdentity(std::string_view config_json) {
  Fnv1a h;
  h.Bytes(config_json.data(), config_json.size());
  return h.Hex();
}

namespace {

// Debian's Abseil has its own absl::string_view (tables.cc says more).
absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }

// True when runs a and b have the same trials and module rows, value for
// value (every column but the run id).
absl::StatusOr<bool> SameRows(Db& db, int64_t a, int64_t b) {
  for (const TableDef* table : {&kTrials, &kModuleTrials}) {
    std::string columns;
    for (const ColumnDef& c : table->columns) {
      // The columns of version 7 (a later step's are not there yet).
      if (c.name != "run_id" && c.since <= 7) {
        absl::StrAppend(&columns, columns.empty() ? "" : ", ", Sv(c.name));
      }
    }
    const std::string one =
        absl::StrCat("SELECT ", columns, " FROM ", Sv(table->name), " WHERE run_id = ");
    MMRL_ASSIGN_OR_RETURN(
        const int64_t differ,
        db.QueryInt64(absl::StrCat("SELECT (SELECT count(*) FROM ", Sv(table->name),
                                   " WHERE run_id = ", a, ") <> (SELECT count(*) FROM ",
                                   Sv(table->name), " WHERE run_id = ", b, ") OR EXISTS (", one, a,
                                   " EXCEPT ", one, b, ")")));
    if (differ != 0) return false;
  }
  return true;
}

}  // namespace

absl::StatusOr<Collapsed> CollapseRunsByIdentity(Db& db) {
  struct Run {
    int64_t run_id = 0;
    std::optional<int64_t> sweep_id;
    std::string run_key;
    bool done = false;
  };
  std::map<std::string, std::vector<Run>> by_identity;  // runs in run_id order
  {
    MMRL_ASSIGN_OR_RETURN(
        Stmt runs,
        db.Prepare("SELECT run_id, sweep_id, run_key, config, status FROM runs ORDER BY run_id",
                   false));
    for (;;) {
      MMRL_ASSIGN_OR_RETURN(const bool row, runs.Step());
      if (!row) break;
      Run r{runs.ColumnInt64(0), std::nullopt, runs.ColumnText(2), runs.ColumnText(4) == "done"};
      if (!runs.ColumnIsNull(1)) r.sweep_id = runs.ColumnInt64(1);
      by_identity[RunIdentity(runs.ColumnText(3))].push_back(std::move(r));
    }
  }
  MMRL_ASSIGN_OR_RETURN(Stmt set_identity,
                        db.Prepare("UPDATE runs SET identity = ?2 WHERE run_id = ?1", false));
  MMRL_ASSIGN_OR_RETURN(
      Stmt link,
      db.Prepare("INSERT INTO sweep_runs(sweep_id, run_key, run_id) VALUES(?1, ?2, ?3)", false));
  // The rows of a merged twin, child tables first (every table naming a run).
  std::vector<Stmt> drop;
  for (const TableDef* table : kTables) {
    if (table->references != kReferencesRuns || table == &kSweepRuns) continue;
    if (table->since > 7) continue;  // added by a later step: not there yet (a v7 twin has none)
    MMRL_ASSIGN_OR_RETURN(
        Stmt d,
        db.Prepare(absl::StrCat("DELETE FROM ", Sv(table->name), " WHERE run_id = ?1"), false));
    drop.push_back(std::move(d));
  }
  MMRL_ASSIGN_OR_RETURN(Stmt d, db.Prepare("DELETE FROM runs WHERE run_id = ?1", false));
  drop.push_back(std::move(d));

  Collapsed out;
  auto Link = [&](const Run& r, int64_t to) -> absl::Status {
    if (!r.sweep_id) return absl::OkStatus();  // a standalone run: no sweep to link
    MMRL_RETURN_IF_ERROR(link.Bind(1, *r.sweep_id));
    MMRL_RETURN_IF_ERROR(link.Bind(2, std::string_view(r.run_key)));
    MMRL_RETURN_IF_ERROR(link.Bind(3, to));
    return link.Run();
  };
  for (const auto& [identity, runs] : by_identity) {
    size_t kept = 0;
    for (size_t i = 0; i < runs.size(); ++i) {
      if (runs[i].done) {
        kept = i;
        break;
      }
    }
    const Run& canonical = runs[kept];
    MMRL_RETURN_IF_ERROR(set_identity.Bind(1, canonical.run_id));
    MMRL_RETURN_IF_ERROR(set_identity.Bind(2, std::string_view(identity)));
    MMRL_RETURN_IF_ERROR(set_identity.Run());
    MMRL_RETURN_IF_ERROR(Link(canonical, canonical.run_id));
    for (size_t i = 0; i < runs.size(); ++i) {
      if (i == kept) continue;
      const Run& twin = runs[i];
      bool merge = !twin.done;
      if (!merge) {
        MMRL_ASSIGN_OR_RETURN(merge, SameRows(db, twin.run_id, canonical.run_id));
      }
      if (!merge) {  // another build's numerics: both kept, this one without identity
        ++out.kept_apart;
        MMRL_RETURN_IF_ERROR(Link(twin, twin.run_id));
        continue;
      }
      ++out.merged;
      MMRL_RETURN_IF_ERROR(Link(twin, canonical.run_id));
      for (Stmt& stmt : drop) {
        MMRL_RETURN_IF_ERROR(stmt.Bind(1, twin.run_id));
        MMRL_RETURN_IF_ERROR(stmt.Run());
      }
    }
  }
  return out;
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
