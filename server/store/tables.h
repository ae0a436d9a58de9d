// The results store's tables, each declared once: its columns (name, SQL
// type, constraint, the schema version that added it), keys and indexes. From
// these declarations come the CREATE statements of a fresh store, the
// migration step of every version (CREATE TABLE for a table that version
// added, ALTER TABLE ADD COLUMN for a column it added to an older table), the
// prepared INSERTs of the writer (results_store.cc) and the column lists of
// the reader (results_reader.cc). Nothing outside server/store/ writes SQL.
//
// To add a column: append it to its table's columns with `since` the new
// schema version, bump kSchemaVersion, write it in results_store.cc and read
// it in results_reader.h, and document it in README.md. Never change or
// remove what a shipped version declared: a database created by it is brought
// up to date by the later steps only (tests/server/results_store_test.cc
// compares the tables of a fresh store with those migrated from hand-made
// version-1, version-2 and version-3 databases).
//
// Thread safety: constant data and pure functions.
#pragma once

#include <cstddef>
#include <iterator>
#include <span>
#include <string>
#include <string_view>

namespace mmrl::store {

// The schema version of this build, in PRAGMA user_version.
inline constexpr int kSchemaVersion = 9;

struct ColumnDef {
  std::string_view name;
  std::string_view type;        // INTEGER, REAL or TEXT
  std::string_view constraint;  // e.g. "NOT NULL CHECK(seed >= 0)"; "" for none
  int since = 1;                // the schema version that added the column
};

struct IndexDef {
  std::string_view name;
  std::string_view columns;  // "sweep_id, status"
  int since = 1;             // the schema version that added the index
  bool unique = false;
};

// Initialised in field order: {name, since, columns, primary_key, unique,
// references, without_rowid, indexes}.
struct TableDef {
  std::string_view name;
  int since = 1;  // the schema version that added the table
  // In on-disk order: a later version's columns come after the earlier ones
  // (ALTER TABLE ADD COLUMN appends).
  std::span<const ColumnDef> columns;
  std::string_view primary_key;  // "run_id, trial"; "" when a column is INTEGER PRIMARY KEY
  std::string_view unique;       // a table UNIQUE constraint's columns, or ""
  std::string_view references;   // "run_id REFERENCES runs(run_id)": a FOREIGN KEY, or ""
  bool without_rowid = false;
  std::span<const IndexDef> indexes;  // created with the table
};

// ---- The tables (README.md documents what each column means) ----------------

inline constexpr ColumnDef kSweepColumns[] = {
    {"sweep_id", "INTEGER", "PRIMARY KEY"},
    {"name", "TEXT", "UNIQUE NOT NULL"},
    {"spec", "TEXT", "NOT NULL"},  // the sweep, JSON
    {"created_at", "TEXT", "NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))"},
};
inline constexpr TableDef kSweeps = {"sweeps", 1, kSweepColumns, "", "", "", false, {}};

inline constexpr ColumnDef kRunColumns[] = {
    {"run_id", "INTEGER", "PRIMARY KEY"},
    {"sweep_id", "INTEGER", "NULL REFERENCES sweeps(sweep_id)"},  // NULL: a standalone `mmrl run`
    {"run_key", "TEXT", "NOT NULL"},
    {"experiment", "TEXT", "NOT NULL"},
    {"agent", "TEXT", "NOT NULL"},
    {"seed", "INTEGER", "NOT NULL CHECK(seed >= 0)"},
    {"trials", "INTEGER", "NOT NULL CHECK(trials >= 1)"},  // requested
    {"config", "TEXT", "NOT NULL"},                        // resolved RunSpec, JSON
    {"status", "TEXT",
     "NOT NULL CHECK(status IN ('pending', 'running', 'done', 'failed', 'cancelled'))"},
    {"error", "TEXT", ""},
    {"created_at", "TEXT", "NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))"},
    {"finished_at", "TEXT", ""},
    {"lease_epoch", "INTEGER", "NOT NULL DEFAULT 0", 2},  // the farm's fencing epoch
    {"attempts", "INTEGER", "NOT NULL DEFAULT 0", 2},     // leases that expired
    // v7: the run's identity, FNV-1a 64 of `config` (the resolved RunSpec,
    // seed and trials included; 16 hex digits): one run per configuration and
    // seed, whichever sweeps planned it (sweep_runs) or `mmrl run` ran it. NULL
    // only for a run the v7 migration kept apart from its twin (their trials
    // differ: another build's numerics).
    {"identity", "TEXT", "", 7},
};
inline constexpr IndexDef kRunIndexes[] = {{"runs_by_sweep_status", "sweep_id, status"},
                                           {"runs_by_identity", "identity", 7, true}};
inline constexpr TableDef kRuns = {"runs", 1,     kRunColumns, "", "sweep_id, run_key",
                                   "",     false, kRunIndexes};

inline constexpr std::string_view kReferencesRuns = "run_id REFERENCES runs(run_id)";

inline constexpr ColumnDef kTrialColumns[] = {
    {"run_id", "INTEGER", "NOT NULL"},
    {"trial", "INTEGER", "NOT NULL"},  // 1-based
    {"steps", "INTEGER", "NOT NULL"},
    {"reward", "REAL", ""},  // NULL if it was NaN
    {"terminated", "INTEGER", "NOT NULL CHECK(terminated IN (0, 1))"},
    {"condition", "INTEGER", "NOT NULL"},
    {"upright_time", "REAL", "", 3},  // pendulum: s with |wrap(th - pi)| < pi/4
};
inline constexpr TableDef kTrials = {
    "trials", 1, kTrialColumns, "run_id, trial", "", kReferencesRuns, true, {}};

inline constexpr ColumnDef kModuleTrialColumns[] = {
    {"run_id", "INTEGER", "NOT NULL"},
    {"trial", "INTEGER", "NOT NULL"},
    {"module", "INTEGER", "NOT NULL"},  // 0-based
    {"responsibility", "REAL", ""},
    {"likelihood", "REAL", ""},  // NULL when the agent reports none
};
inline constexpr TableDef kModuleTrials = {"module_trials",
                                           1,
                                           kModuleTrialColumns,
                                           "run_id, trial, module",
                                           "",
                                           kReferencesRuns,
                                           true,
                                           {}};

inline constexpr ColumnDef kSnapshotColumns[] = {
    {"run_id", "INTEGER", "NOT NULL"}, {"trial", "INTEGER", "NOT NULL"},
    {"module", "INTEGER", "NOT NULL"}, {"kind", "TEXT", "NOT NULL"},
    {"data", "TEXT", "NOT NULL"},  // JSON array of numbers ("%.17g"), null for a non-finite value
};
inline constexpr TableDef kSnapshots = {
    "snapshots", 1, kSnapshotColumns, "run_id, trial, module, kind", "", kReferencesRuns, true, {}};

// v3: further named per-trial scalars (TrialMetrics::scalars), e.g. sigma.
inline constexpr ColumnDef kTrialMetricColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 3},
    {"trial", "INTEGER", "NOT NULL", 3},
    {"name", "TEXT", "NOT NULL", 3},
    {"value", "REAL", "", 3},  // NULL if it was NaN
};
inline constexpr TableDef kTrialMetrics = {
    "trial_metrics", 3, kTrialMetricColumns, "run_id, trial, name", "", kReferencesRuns, true, {}};

// v3: further named per-module scalars (TrialMetrics::module_scalars), e.g. a21.
inline constexpr ColumnDef kModuleMetricColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 3},
    {"trial", "INTEGER", "NOT NULL", 3},
    {"module", "INTEGER", "NOT NULL", 3},
    {"name", "TEXT", "NOT NULL", 3},
    {"value", "REAL", "", 3},
};
inline constexpr TableDef kModuleMetrics = {"module_metrics",
                                            3,
                                            kModuleMetricColumns,
                                            "run_id, trial, module, name",
                                            "",
                                            kReferencesRuns,
                                            true,
                                            {}};

// v3: per-step traces of the trials a run was asked to trace.
inline constexpr ColumnDef kTraceColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 3},
    {"trial", "INTEGER", "NOT NULL", 3},
    {"columns", "TEXT", "NOT NULL", 3},  // JSON array of column names
    {"data", "TEXT", "NOT NULL", 3},     // JSON array of numbers, the rows concatenated
};
inline constexpr TableDef kTraces = {
    "traces", 3, kTraceColumns, "run_id, trial", "", kReferencesRuns, true, {}};

// v4: where each run came from, one row per committed run (README.md's
// "Provenance"): the executing binary's build and numerics fingerprint
// (runner/provenance.h), the process, the attempt and the run's timing. A run
// committed by an older build (or before v4) has no row: "unknown".
inline constexpr ColumnDef kProvenanceColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 4},
    {"version", "TEXT", "", 4},     // the project's version, "0.1.0"
    {"git_commit", "TEXT", "", 4},  // 40 hex digits at build time; "" unknown
    {"git_dirty", "INTEGER", "NOT NULL CHECK(git_dirty IN (0, 1))", 4},
    {"diff_hash", "TEXT", "", 4},  // of the uncommitted changes; "" when clean
    {"compiler", "TEXT", "", 4},
    {"flags", "TEXT", "", 4},
    {"eigen", "TEXT", "", 4},
    {"tbb", "TEXT", "", 4},
    {"protobuf", "TEXT", "", 4},
    {"grpc", "TEXT", "", 4},
    {"sqlite", "TEXT", "", 4},
    {"fingerprint", "TEXT", "", 4},  // numerics fingerprint, 16 hex digits
    {"host", "TEXT", "", 4},
    {"pid", "INTEGER", "", 4},
    {"threads", "INTEGER", "", 4},  // the executing pool's threads
    // 1 + the run's expired leases or failed commits before this commit, over
    // every round (the retries rows' attempts included)
    {"attempt", "INTEGER", "NOT NULL", 4},
    {"started_at", "TEXT", "", 4},  // ISO 8601 UTC, ms, as measured by the executor
    {"finished_at", "TEXT", "", 4},
    {"duration_s", "REAL", "", 4},  // monotonic
};
inline constexpr TableDef kProvenance = {
    "provenance", 4, kProvenanceColumns, "run_id", "", kReferencesRuns, false, {}};

// v5: a run put back in the queue by `mmrl resume` (a cancelled run) or
// `mmrl retry` (a failed or cancelled run), one row per re-queue: what the run
// had before (its status, expired leases or failed commits, error and finish
// time), kept here because the run's own columns start over (runs.attempts 0,
// error NULL) for its new round.
inline constexpr ColumnDef kRetryColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 5},
    {"retry", "INTEGER", "NOT NULL CHECK(retry >= 1)", 5},  // 1 for the run's first re-queue
    {"command", "TEXT", "NOT NULL CHECK(command IN ('resume', 'retry'))", 5},
    {"status", "TEXT", "NOT NULL CHECK(status IN ('failed', 'cancelled'))", 5},  // before
    {"attempts", "INTEGER", "NOT NULL", 5},  // runs.attempts before
    {"error", "TEXT", "", 5},                // runs.error before
    {"finished_at", "TEXT", "", 5},          // runs.finished_at before
    {"retried_at", "TEXT", "NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))", 5},
};
inline constexpr TableDef kRetries = {
    "retries", 5, kRetryColumns, "run_id, retry", "", kReferencesRuns, true, {}};

// v7: which runs each sweep planned, under its own run key. A run planned by
// several sweeps (the same configuration and seed) is one runs row, linked
// from each of them; its runs.sweep_id and runs.run_key are those of the sweep
// that planned it first. A standalone `mmrl run` has no row here.
inline constexpr ColumnDef kSweepRunColumns[] = {
    {"sweep_id", "INTEGER", "NOT NULL REFERENCES sweeps(sweep_id)", 7},
    {"run_key", "TEXT", "NOT NULL", 7},  // unique within the sweep (runner/sweep.h)
    {"run_id", "INTEGER", "NOT NULL", 7},
};
inline constexpr IndexDef kSweepRunIndexes[] = {{"sweep_runs_by_run", "run_id", 7}};
inline constexpr TableDef kSweepRuns = {
    "sweep_runs",    7,    kSweepRunColumns, "sweep_id, run_key", "",
    kReferencesRuns, true, kSweepRunIndexes};

// v8: the reduction of a run's module rows over a window of its trials (a
// modular run's final window, the last fifth; runner/recording.h), per module
// and condition, whatever the run's recording kept of module_trials: what
// Section 4.1's specialisation reads (core/hunting/specialisation.h).
inline constexpr ColumnDef kModuleWindowColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 8},
    {"first_trial", "INTEGER", "NOT NULL", 8},  // the window's trials, 1-based inclusive
    {"last_trial", "INTEGER", "NOT NULL", 8},
    {"module", "INTEGER", "NOT NULL", 8},                     // 0-based
    {"condition", "INTEGER", "NOT NULL", 8},                  // trials.condition
    {"trials", "INTEGER", "NOT NULL CHECK(trials >= 0)", 8},  // of that condition, steps > 0
    {"responsibility", "REAL", "", 8},  // mean over those trials; NULL when trials is 0
    {"likelihood", "REAL", "", 8},      // NULL also when the agent reports none
};
inline constexpr TableDef kModuleWindows = {"module_windows",
                                            8,
                                            kModuleWindowColumns,
                                            "run_id, last_trial, module, condition",
                                            "",
                                            kReferencesRuns,
                                            true,
                                            {}};

// v9: a run recorded as epochs (config.proto Recording.trials EPOCHS) has
// these rows instead of trials rows: per epoch of its trials and per
// condition that occurs in it, their count and sums (runner/recording.h
// ReduceToEpochs). A mean over whole epochs is exact from them.
inline constexpr ColumnDef kTrialEpochColumns[] = {
    {"run_id", "INTEGER", "NOT NULL", 9},
    {"first_trial", "INTEGER", "NOT NULL", 9},  // the epoch's trials, 1-based inclusive
    {"last_trial", "INTEGER", "NOT NULL", 9},
    {"condition", "INTEGER", "NOT NULL", 9},                  // trials.condition
    {"trials", "INTEGER", "NOT NULL CHECK(trials >= 1)", 9},  // of that condition in the epoch
    {"steps", "INTEGER", "NOT NULL", 9},                      // their sum
    {"reward", "REAL", "", 9},  // the sum of their rewards that were not NaN; NULL if it is NaN
    {"reward_trials", "INTEGER", "NOT NULL", 9},  // how many those were
    {"terminated", "INTEGER", "NOT NULL", 9},     // how many ended in a terminal state
};
inline constexpr TableDef kTrialEpochs = {
    "trial_epochs", 9, kTrialEpochColumns, "run_id, last_trial, condition", "", kReferencesRuns,
    true,           {}};

// The trials columns after condition hold named per-trial scalars
// (TrialMetrics::scalars) of the same name: the writer fills them by name and
// the reader returns them by TrialScalar(name) (TrialRow::scalars).
inline constexpr size_t kFirstTrialScalar = 6;
inline constexpr std::span<const ColumnDef> kTrialScalarColumns =
    kTrials.columns.subspan(kFirstTrialScalar);
inline constexpr size_t kTrialScalarCount = std::size(kTrialColumns) - kFirstTrialScalar;

// Every table, in creation order (a table's references come before it).
inline constexpr const TableDef* kTables[] = {
    &kSweeps,       &kRuns,          &kTrials,     &kModuleTrials, &kSnapshots,
    &kTrialMetrics, &kModuleMetrics, &kTraces,     &kProvenance,   &kRetries,
    &kSweepRuns,    &kModuleWindows, &kTrialEpochs};

// ---- The views (v6): stable, documented read-only queries over the tables ----
//
// A view is created with the tables of a fresh store and by the migration
// step of its `since` version; its columns are a promise to users (sqlite3,
// pandas: README.md "Views"), so a shipped view is never edited: a change is a
// new view, or DROP and CREATE in a later step. The SQL is in views.cc; the
// reader runs the same SELECT inline, so that a store of an older version
// (read-only, never migrated) answers the same questions.
struct ViewDef {
  std::string_view name;
  int since = 1;
  std::string_view select;  // the view's body
};
// run_config (run, scope, key, value) and run_summary (one row per run).
std::span<const ViewDef> Views();
const ViewDef& ViewNamed(std::string_view name);  // aborts for an unknown name

// The index of column `name` in `table` (a compile-time error when used in a
// constant expression and there is no such column).
constexpr int ColumnIndex(const TableDef& table, std::string_view name) {
  for (size_t i = 0; i < table.columns.size(); ++i) {
    if (table.columns[i].name == name) return static_cast<int>(i);
  }
  throw "no such column";  // not a constant expression: fails the build
}

// The index of the named scalar column `name` of trials in kTrialScalarColumns.
constexpr size_t TrialScalar(std::string_view name) {
  return static_cast<size_t>(ColumnIndex(kTrials, name)) - kFirstTrialScalar;
}

// ---- SQL generated from the declarations --------------------------------------

// CREATE TABLE (and its indexes) with the columns of schema version `version`.
std::string CreateTableSql(const TableDef& table, int version = kSchemaVersion);
// The statements that create a fresh store at kSchemaVersion (tables, then views).
std::string CreateSchemaSql();
// The step from version `to_version - 1` to `to_version` (1..kSchemaVersion):
// the tables it adds, the columns it adds to older tables and its views.
std::string MigrationSql(int to_version);
// CREATE VIEW of `view`.
std::string CreateViewSql(const ViewDef& view);
// "INSERT INTO t(c1, .., cn) VALUES(?1, .., ?n)" over every column, with
// `rows` > 1: that many rows, the first column (the run id) bound once as ?1
// and the others numbered on ("(?1, ?2, ..), (?1, ?k, ..)"). `verb` is
// "INSERT" or "INSERT OR FAIL".
std::string InsertSql(const TableDef& table, int rows = 1, std::string_view verb = "INSERT");
// "c1, c2, .." of `table`'s columns, each prefixed by `prefix` ("t.").
std::string ColumnList(const TableDef& table, std::string_view prefix = "");

}  // namespace mmrl::store
