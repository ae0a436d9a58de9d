#include "server/store/results_reader.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstddef>
#include <set>
#include <tuple>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "base/status_macros.h"
#include "server/store/schema.h"
#include "server/store/sqlite.h"
#include "server/store/tables.h"

namespace mmrl::store {
namespace {

// How long a read waits for a lock (WAL recovery by another connection), in ms.
constexpr int kBusyTimeoutMs = 5000;

absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }

absl::StatusOr<std::set<std::string>> Columns(Db& db, std::string_view table) {
  MMRL_ASSIGN_OR_RETURN(Stmt stmt, db.Prepare("SELECT name FROM pragma_table_info(?1)", false));
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, table));
  std::set<std::string> names;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    names.insert(stmt.ColumnText(0));
  }
  return names;
}

bool HasAll(const std::set<std::string>& columns, const std::vector<std::string>& need) {
  for (const std::string& c : need) {
    if (columns.count(c) == 0) return false;
  }
  return true;
}

// Binds ?1 to `value`, or NULL when empty (the statements' "?1 IS NULL OR ...").
absl::Status BindOptional(Stmt& stmt, const std::optional<std::string>& value) {
  if (value) return stmt.Bind(1, std::string_view(*value));
  return stmt.BindNull(1);
}

std::optional<double> OptionalDouble(const Stmt& stmt, int col) {
  if (stmt.ColumnIsNull(col)) return std::nullopt;
  return stmt.ColumnDouble(col);
}

// The latest trial a one-row "SELECT max(trial) ... WHERE run_id = ?1" finds.
absl::StatusOr<std::optional<int>> MaxTrial(Stmt& stmt, int64_t run_id) {
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row || stmt.ColumnIsNull(0)) return std::optional<int>();
  return std::optional<int>(static_cast<int>(stmt.ColumnInt64(0)));
}

// Every row of `stmt` for run `run_id` (its one parameter), made by `make`.
template <class Row, class Make>
absl::StatusOr<std::vector<Row>> RunRows(Stmt& stmt, int64_t run_id, Make make) {
  std::vector<Row> rows;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    rows.push_back(make(stmt));
  }
  return rows;
}

}  // namespace

struct ResultsReader::Impl {
  Db db;  // declared first, destroyed last
  StoreLayout layout;
  Stmt has_sweep;           // ?1 name
  Stmt sweep_names;         // ?1 name or NULL
  Stmt sweep_spec;          // ?1 name
  Stmt runs_not_done;       // ?1 sweep name or NULL
  Stmt sweep_runs;          // ?1 sweep name
  Stmt stored_run_status;   // ?1 identity, ?2 config
  Stmt done_runs;           // ?1 sweep name or NULL
  Stmt trials;              // ?1 run_id
  Stmt module_trials;       // ?1 run_id, ?2 first trial
  Stmt a21_and_b;           // ?1 run_id (only with an a21 source)
  Stmt latest_snapshot;     // ?1 run_id, ?2 kind
  Stmt snapshot_trials;     // ?1 run_id
  Stmt snapshots;           // ?1 run_id, ?2 trial
  Stmt latest_trace;        // ?1 run_id (only with traces)
  Stmt trace;               // ?1 run_id, ?2 trial (only with traces)
  Stmt final_window_means;  // ?1 sweep name
  Stmt trial_metrics;       // ?1 run_id, ?2 JSON array of names (only with trial_metrics)
  Stmt module_values;       // ?1 run_id, ?2 column (responsibility or likelihood)
  Stmt module_metric;       // ?1 run_id, ?2 name (only with module_metrics)
  Stmt trial_metric_names;  // ?1 sweep name or NULL (only with trial_metrics)
  Stmt build_summary;       // ?1 sweep name or NULL
  Stmt run_summaries;       // ?1 sweep name, ?2 run_id, ?3 run_key, each or NULL
  Stmt run_provenance;      // ?1 run_id (only with provenance)
  Stmt module_windows;      // ?1 run_id (only with module_windows)
  Stmt trial_epochs;        // ?1 run_id (only with trial_epochs)
  Stmt final_epoch_means;   // ?1 sweep name (only with trial_epochs)

  absl::Status ReadLayout();
  absl::Status PrepareStatements();
};

absl::Status ResultsReader::Impl::ReadLayout() {
  absl::StatusOr<int64_t> version = db.QueryInt64("PRAGMA user_version");
  if (!version.ok()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", db.path(), "' is not a readable SQLite database: ", version.status().message()));
  }
  layout.schema_version = *version;
  // What the reads need of version 1, by table.
  const std::tuple<const TableDef*, std::vector<std::string>> required[] = {
      {&kRuns,
       {"run_id", "sweep_id", "run_key", "experiment", "agent", "seed", "trials", "config",
        "status"}},
      {&kTrials, {"run_id", "trial", "steps", "reward", "condition"}},
      {&kModuleTrials, {"run_id", "trial", "module", "likelihood"}},
      {&kSnapshots, {"run_id", "trial", "module", "kind", "data"}},
      {&kSweeps, {"sweep_id", "name"}},
  };
  std::set<std::string> trial_columns, module_columns;
  for (const auto& [table, need] : required) {
    MMRL_ASSIGN_OR_RETURN(const std::set<std::string> columns, Columns(db, table->name));
    for (const std::string& c : need) {
      if (columns.count(c) == 0) {
        return absl::FailedPreconditionError(absl::StrCat(
            "'", db.path(), "' is not an mmrl-farm results store (schema version ",
            layout.schema_version, "): table ", Sv(table->name), " has no column ", c));
      }
    }
    if (table == &kTrials) trial_columns = columns;
    if (table == &kModuleTrials) module_columns = columns;
  }
  layout.upright_column = trial_columns.count("upright_time") > 0 ? "upright_time"
                          : trial_columns.count("t_up") > 0       ? "t_up"
                                                                  : "";
  for (size_t i = 0; i < kTrialScalarCount; ++i) {
    layout.has_trial_scalar[i] = trial_columns.count(std::string(kTrialScalarColumns[i].name)) > 0;
  }
  layout.has_trial_scalar[TrialScalar("upright_time")] = !layout.upright_column.empty();
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> metric_columns,
                        Columns(db, kModuleMetrics.name));
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> trace_columns, Columns(db, kTraces.name));
  if (HasAll(metric_columns, {"run_id", "trial", "module", "name", "value"})) {
    layout.a21_source = "module_metrics";
  } else if (module_columns.count("a21") > 0) {
    layout.a21_source = "module_trials.a21";
  }
  layout.has_traces = HasAll(trace_columns, {"run_id", "trial", "columns", "data"});
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> trial_metric_columns,
                        Columns(db, kTrialMetrics.name));
  layout.has_trial_metrics = HasAll(trial_metric_columns, {"run_id", "trial", "name", "value"});
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> provenance_columns,
                        Columns(db, kProvenance.name));
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> sweep_run_columns,
                        Columns(db, kSweepRuns.name));
  layout.has_sweep_runs = HasAll(sweep_run_columns, {"sweep_id", "run_key", "run_id"});
  layout.has_provenance = true;
  for (const ColumnDef& c : kProvenance.columns) {
    layout.has_provenance = layout.has_provenance && provenance_columns.count(std::string(c.name));
  }
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> window_columns,
                        Columns(db, kModuleWindows.name));
  layout.has_module_windows = true;
  for (const ColumnDef& c : kModuleWindows.columns) {
    layout.has_module_windows =
        layout.has_module_windows && window_columns.count(std::string(c.name)) > 0;
  }
  MMRL_ASSIGN_OR_RETURN(const std::set<std::string> epoch_columns, Columns(db, kTrialEpochs.name));
  layout.has_trial_epochs = true;
  for (const ColumnDef& c : kTrialEpochs.columns) {
    layout.has_trial_epochs =
        layout.has_trial_epochs && epoch_columns.count(std::string(c.name)) > 0;
  }
  return absl::OkStatus();
}

absl::Status ResultsReader::Impl::PrepareStatements() {
  // The named scalar columns of trials, NULL where the store has none.
  std::string scalars;
  for (size_t i = 0; i < kTrialScalarCount; ++i) {
    const std::string_view name = i == TrialScalar("upright_time") && !layout.upright_column.empty()
                                      ? std::string_view(layout.upright_column)
                                      : kTrialScalarColumns[i].name;
    absl::StrAppend(&scalars, ", ", layout.has_trial_scalar[i] ? Sv(name) : "NULL");
  }
  struct Statement {
    Stmt* stmt;
    std::string sql;
  };
  // Which runs each sweep planned, under its run keys: sweep_runs (v7), or in
  // an older store each run's own sweep and key. "{M}" in a statement below.
  const std::string members =
      layout.has_sweep_runs
          ? "sweep_runs"
          : "(SELECT sweep_id, run_key, run_id FROM runs WHERE sweep_id IS NOT NULL)";
  const auto M = [&](std::string_view sql) {
    return absl::StrReplaceAll(Sv(sql), {{"{M}", members}});
  };
  std::vector<Statement> statements = {
      {&has_sweep, "SELECT 1 FROM sweeps WHERE name = ?1"},
      {&sweep_names, "SELECT name FROM sweeps WHERE (?1 IS NULL OR name = ?1) ORDER BY sweep_id"},
      {&sweep_spec, "SELECT spec FROM sweeps WHERE name = ?1"},
      {&runs_not_done,
       M("SELECT count(DISTINCT r.run_id) FROM runs r LEFT JOIN {M} m ON m.run_id = r.run_id "
         "LEFT JOIN sweeps s ON s.sweep_id = m.sweep_id "
         "WHERE r.status <> 'done' AND (?1 IS NULL OR s.name = ?1)")},
      {&stored_run_status,
       layout.has_sweep_runs
           ? "SELECT status FROM runs WHERE identity = ?1 AND config = ?2"
           : "SELECT status FROM runs WHERE ?1 IS NOT NULL AND config = ?2 ORDER BY status = "
             "'done' DESC LIMIT 1"},
      {&sweep_runs,
       M("SELECT m.run_key, r.status FROM {M} m JOIN sweeps s ON s.sweep_id = m.sweep_id "
         "JOIN runs r ON r.run_id = m.run_id WHERE s.name = ?1 ORDER BY r.run_id, m.run_key")},
      // One row per sweep that planned the run (and one, sweep '', for a
      // standalone run), under that sweep's run key.
      {&done_runs,
       M("SELECT r.run_id, coalesce(s.name, ''), coalesce(m.run_key, r.run_key), r.experiment, "
         "r.agent, r.seed, r.trials, r.config, CASE WHEN json_valid(r.config) THEN "
         "json_remove(r.config, '$.seed', '$.snapshot_trials', '$.snapshotTrials') ELSE r.config "
         "END FROM runs r LEFT JOIN {M} m ON m.run_id = r.run_id LEFT JOIN sweeps s ON "
         "s.sweep_id = m.sweep_id WHERE r.status = 'done' AND (?1 IS NULL OR s.name = ?1) "
         "ORDER BY r.run_id, m.sweep_id, m.run_key")},
      {&trials, absl::StrCat("SELECT trial, steps, reward, condition", scalars,
                             ", terminated FROM trials WHERE run_id = ?1 ORDER BY trial")},
      {&module_trials,
       "SELECT trial, module, likelihood FROM module_trials WHERE run_id = ?1 AND trial >= ?2 "
       "ORDER BY trial, module"},
      {&module_values,
       "SELECT trial, module, CASE ?2 WHEN 'responsibility' THEN responsibility ELSE likelihood "
       "END FROM module_trials WHERE run_id = ?1 ORDER BY trial, module"},
      {&latest_snapshot, "SELECT max(trial) FROM snapshots WHERE run_id = ?1 AND kind = ?2"},
      {&snapshot_trials, "SELECT DISTINCT trial FROM snapshots WHERE run_id = ?1 ORDER BY trial"},
      {&snapshots,
       "SELECT module, kind, data FROM snapshots WHERE run_id = ?1 AND trial = ?2 "
       "ORDER BY kind, module"},
      {&final_window_means,
       M("SELECT m.run_key, CASE r.experiment WHEN 'hunting' THEN avg(t.steps) ELSE "
         "avg(t.reward) END FROM {M} m JOIN sweeps s ON s.sweep_id = m.sweep_id JOIN runs r ON "
         "r.run_id = m.run_id JOIN trials t ON t.run_id = r.run_id WHERE s.name = ?1 AND "
         "r.status = 'done' AND t.trial > r.trials - max(1, r.trials / 5) GROUP BY m.run_key "
         "ORDER BY m.run_key")},
  };
  if (layout.a21_source == "module_metrics") {
    statements.push_back({&module_metric,
                          "SELECT trial, module, value FROM module_metrics WHERE run_id = ?1 AND "
                          "name = ?2 ORDER BY trial, module"});
    statements.push_back({&a21_and_b,
                          "SELECT trial, module, value, name = 'b' FROM module_metrics WHERE "
                          "run_id = ?1 AND name IN ('a21', 'b') ORDER BY trial, module"});
  } else if (!layout.a21_source.empty()) {
    statements.push_back(
        {&a21_and_b,
         "SELECT trial, module, a21, 0 FROM module_trials WHERE run_id = ?1 ORDER BY trial, "
         "module"});
  }
  if (layout.has_trial_metrics) {
    statements.push_back({&trial_metrics,
                          "SELECT trial, name, value FROM trial_metrics WHERE run_id = ?1 AND name "
                          "IN (SELECT value FROM json_each(?2)) AND value IS NOT NULL "
                          "ORDER BY trial, name"});
    statements.push_back(
        {&trial_metric_names,
         M("SELECT DISTINCT name FROM trial_metrics WHERE ?1 IS NULL OR run_id IN (SELECT "
           "m.run_id FROM {M} m JOIN sweeps s ON s.sweep_id = m.sweep_id WHERE s.name = ?1) "
           "ORDER BY name")});
  }
  // The build columns (kProvenance's, from version to fingerprint), grouped.
  static constexpr char kBuildColumns[] =
      "p.version, p.git_commit, p.git_dirty, p.diff_hash, p.compiler, p.flags, p.eigen, p.tbb, "
      "p.protobuf, p.grpc, p.sqlite, p.fingerprint";
  // Each run once, whichever sweeps planned it.
  const std::string in_sweep =
      M("(?1 IS NULL OR r.run_id IN (SELECT m.run_id FROM {M} m JOIN sweeps s ON s.sweep_id = "
        "m.sweep_id WHERE s.name = ?1))");
  statements.push_back(
      {&build_summary,
       layout.has_provenance
           ? absl::StrCat("SELECT p.run_id IS NOT NULL, ", kBuildColumns,
                          ", count(*), count(DISTINCT p.host) FROM runs r LEFT JOIN provenance p "
                          "ON p.run_id = r.run_id WHERE r.status = 'done' AND ",
                          in_sweep, " GROUP BY 1, ", kBuildColumns, " ORDER BY min(r.run_id)")
           : absl::StrCat("SELECT 0, '', '', 0, '', '', '', '', '', '', '', '', '', count(*), 0 "
                          "FROM runs r WHERE r.status = 'done' AND ",
                          in_sweep, " HAVING count(*) > 0")});
  // run_summary's SELECT, its upright column that of this store (NULL: none).
  const std::string upright =
      layout.upright_column.empty() ? ".trial * NULL" : "." + layout.upright_column;
  const std::string summary =
      absl::StrReplaceAll(Sv(ViewNamed("run_summary").select), {{".upright_time", upright}});
  // A run recorded as epochs (v9: hunting only, its final window and the
  // 200-trial epochs on whole epochs) has no trials rows, so the view's
  // final and trials to criterion are NULL for it: the reader takes them from
  // its epochs, the same numbers (integer sums of steps).
  std::string summary_stats = "v.final_metric, v.final, v.trials_to_criterion, v.success";
  if (layout.has_trial_epochs) {
    const std::string final_epochs =
        "(SELECT sum(e.steps) * 1.0 / sum(e.trials) FROM trial_epochs e WHERE e.run_id = "
        "v.run_id AND e.first_trial > v.trials - max(1, v.trials / 5))";
    summary_stats = absl::StrCat(
        "v.final_metric, CASE WHEN v.final IS NULL AND v.status = 'done' THEN ", final_epochs,
        " ELSE v.final END, CASE WHEN v.final IS NULL AND v.status = 'done' AND "
        "v.experiment = 'hunting' AND EXISTS (SELECT 1 FROM trial_epochs e WHERE e.run_id = "
        "v.run_id) THEN (SELECT ((e.first_trial - 1) / 200 + 1) * 200 FROM trial_epochs e WHERE "
        "e.run_id = v.run_id GROUP BY (e.first_trial - 1) / 200 HAVING sum(e.trials) = 200 AND "
        "sum(e.steps) <= 2000 ORDER BY 1 LIMIT 1) ELSE v.trials_to_criterion END, CASE WHEN "
        "v.final IS NULL AND v.status = 'done' AND v.experiment = 'hunting' THEN ",
        final_epochs, " <= 6 ELSE v.success END");
  }
  statements.push_back(
      {&run_summaries,
       // Without a sweep: each run once, under the sweep that planned it first
       // (the view's row); with one: its runs, under its own run keys.
       absl::StrCat(
           "SELECT v.run_id, coalesce(s.name, ''), coalesce(m.run_key, v.run_key), v.experiment, "
           "v.agent, v.seed, v.trials, v.status, coalesce(v.config, ''), r.config, ",
           summary_stats, " FROM (", summary,
           M(") v JOIN runs r ON r.run_id = v.run_id LEFT JOIN {M} m ON m.run_id = v.run_id "
             "AND (?1 IS NOT NULL OR (m.sweep_id = r.sweep_id AND m.run_key = r.run_key)) "
             "LEFT JOIN sweeps s ON s.sweep_id = m.sweep_id WHERE (?1 IS NULL OR s.name = ?1) "
             "AND (?2 IS NULL OR v.run_id = ?2) AND (?3 IS NULL OR coalesce(m.run_key, "
             "v.run_key) = ?3) ORDER BY v.run_id, m.sweep_id, m.run_key"))});
  if (layout.has_provenance) {
    std::string columns;
    for (const ColumnDef& c : kProvenance.columns) {
      if (c.name != "run_id") absl::StrAppend(&columns, columns.empty() ? "" : ", ", Sv(c.name));
    }
    statements.push_back(
        {&run_provenance, absl::StrCat("SELECT ", columns, " FROM provenance WHERE run_id = ?1")});
  }
  if (layout.has_module_windows) {
    statements.push_back(
        {&module_windows,
         "SELECT first_trial, last_trial, module, condition, trials, responsibility, likelihood "
         "FROM module_windows WHERE run_id = ?1 ORDER BY last_trial, module, condition"});
  }
  if (layout.has_trial_epochs) {
    statements.push_back(
        {&trial_epochs,
         "SELECT first_trial, last_trial, condition, trials, steps, reward, reward_trials, "
         "terminated FROM trial_epochs WHERE run_id = ?1 ORDER BY last_trial, condition"});
    // final_window_means of the runs recorded as epochs: the epochs within the
    // final window (all of it when it starts on an epoch, as the sweeps'
    // claims require at planning; runner/claim_spec.cc).
    statements.push_back(
        {&final_epoch_means,
         M("SELECT m.run_key, CASE r.experiment WHEN 'hunting' THEN sum(e.steps) * 1.0 / "
           "sum(e.trials) ELSE sum(e.reward) / sum(e.reward_trials) END FROM {M} m JOIN sweeps s "
           "ON s.sweep_id = m.sweep_id JOIN runs r ON r.run_id = m.run_id JOIN trial_epochs e ON "
           "e.run_id = r.run_id WHERE s.name = ?1 AND r.status = 'done' AND e.first_trial > "
           "r.trials - max(1, r.trials / 5) GROUP BY m.run_key ORDER BY m.run_key")});
  }
  if (layout.has_traces) {
    statements.push_back({&latest_trace, "SELECT max(trial) FROM traces WHERE run_id = ?1"});
    statements.push_back(
        {&trace, "SELECT columns, data FROM traces WHERE run_id = ?1 AND trial = ?2"});
  }
  for (Statement& s : statements) {
    MMRL_ASSIGN_OR_RETURN(*s.stmt, db.Prepare(s.sql));
  }
  return absl::OkStatus();
}

ResultsReader::ResultsReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ResultsReader::~ResultsReader() = default;

absl::StatusOr<std::unique_ptr<ResultsReader>> ResultsReader::Open(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  // On read-only media a WAL store opens immutable (Db::OpenForReading).
  absl::StatusOr<Db> db = Db::OpenForReading(path);
  if (!db.ok()) {
    // Not SQLite's error: OpenForReading's own, saying how to read it.
    if (!SqliteResultCode(db.status())) return db.status();
    return absl::FailedPreconditionError(
        absl::StrCat("'", path, "' is not a readable SQLite database: ", db.status().message()));
  }
  impl->db = std::move(*db);
  const int rc = sqlite3_busy_timeout(impl->db.get(), kBusyTimeoutMs);
  if (rc != SQLITE_OK) return impl->db.Error(rc, "set busy timeout");
  MMRL_RETURN_IF_ERROR(impl->ReadLayout());
  MMRL_RETURN_IF_ERROR(impl->PrepareStatements());
  return std::unique_ptr<ResultsReader>(new ResultsReader(std::move(impl)));
}

const StoreLayout& ResultsReader::layout() const { return impl_->layout; }

absl::Status ResultsReader::BeginRead() { return impl_->db.Exec("BEGIN"); }
absl::Status ResultsReader::EndRead() { return impl_->db.Exec("COMMIT"); }

absl::StatusOr<bool> ResultsReader::HasSweep(const std::string& name) {
  Stmt& stmt = impl_->has_sweep;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, std::string_view(name)));
  return stmt.Step();
}

absl::StatusOr<std::optional<std::string>> ResultsReader::SweepSpec(const std::string& name) {
  Stmt& stmt = impl_->sweep_spec;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, std::string_view(name)));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(stmt.ColumnText(0));
}

absl::StatusOr<std::vector<std::string>> ResultsReader::SweepNames(
    const std::optional<std::string>& only) {
  Stmt& stmt = impl_->sweep_names;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, only));
  std::vector<std::string> names;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    names.push_back(stmt.ColumnText(0));
  }
  return names;
}

absl::StatusOr<int64_t> ResultsReader::CountRunsNotDone(const std::optional<std::string>& sweep) {
  Stmt& stmt = impl_->runs_not_done;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, sweep));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  return row ? stmt.ColumnInt64(0) : 0;
}

absl::StatusOr<std::optional<std::string>> ResultsReader::StoredRunStatus(
    const std::string& config_json) {
  Stmt& stmt = impl_->stored_run_status;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, std::string_view(RunIdentity(config_json))));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, std::string_view(config_json)));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(stmt.ColumnText(0));
}

absl::StatusOr<std::vector<std::pair<std::string, std::string>>> ResultsReader::SweepRuns(
    const std::string& sweep) {
  Stmt& stmt = impl_->sweep_runs;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, std::string_view(sweep)));
  std::vector<std::pair<std::string, std::string>> runs;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    runs.emplace_back(stmt.ColumnText(0), stmt.ColumnText(1));
  }
  return runs;
}

absl::StatusOr<std::vector<DoneRunRow>> ResultsReader::DoneRuns(
    const std::optional<std::string>& sweep) {
  Stmt& stmt = impl_->done_runs;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, sweep));
  std::vector<DoneRunRow> runs;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    DoneRunRow& r = runs.emplace_back();
    r.run_id = stmt.ColumnInt64(0);
    r.sweep = stmt.ColumnText(1);
    r.run_key = stmt.ColumnText(2);
    r.experiment = stmt.ColumnText(3);
    r.agent = stmt.ColumnText(4);
    r.seed = stmt.ColumnInt64(5);
    r.trials = static_cast<int>(stmt.ColumnInt64(6));
    r.config_json = stmt.ColumnText(7);
    r.config_without_seed = stmt.ColumnText(8);
  }
  return runs;
}

// The trials statement's columns: trial, steps, reward, condition, then the
// named scalar columns.
int TrialRow::trial() const { return static_cast<int>(stmt_->ColumnInt64(0)); }
int TrialRow::steps() const { return static_cast<int>(stmt_->ColumnInt64(1)); }
std::optional<double> TrialRow::reward() const { return OptionalDouble(*stmt_, 2); }
int TrialRow::condition() const { return static_cast<int>(stmt_->ColumnInt64(3)); }
std::optional<double> TrialRow::scalar(size_t index) const {
  return OptionalDouble(*stmt_, 4 + static_cast<int>(index));
}
bool TrialRow::terminated() const {
  return stmt_->ColumnInt64(4 + static_cast<int>(kTrialScalarCount)) != 0;
}

absl::Status ResultsReader::ForEachRunSummary(const RunFilter& filter,
                                              absl::FunctionRef<void(const RunSummaryRow&)> f) {
  Stmt& stmt = impl_->run_summaries;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, filter.sweep));
  MMRL_RETURN_IF_ERROR(filter.run_id ? stmt.Bind(2, *filter.run_id) : stmt.BindNull(2));
  MMRL_RETURN_IF_ERROR(filter.run_key ? stmt.Bind(3, std::string_view(*filter.run_key))
                                      : stmt.BindNull(3));
  RunSummaryRow r;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    r.run_id = stmt.ColumnInt64(0);
    r.sweep = stmt.ColumnText(1);
    r.run_key = stmt.ColumnText(2);
    r.experiment = stmt.ColumnText(3);
    r.agent = stmt.ColumnText(4);
    r.seed = stmt.ColumnInt64(5);
    r.trials = static_cast<int>(stmt.ColumnInt64(6));
    r.status = stmt.ColumnText(7);
    r.config_flat = stmt.ColumnText(8);
    r.config_json = stmt.ColumnText(9);
    r.final_metric = stmt.ColumnText(10);
    r.final = OptionalDouble(stmt, 11);
    r.trials_to_criterion = OptionalDouble(stmt, 12);
    r.success =
        stmt.ColumnIsNull(13) ? std::nullopt : std::optional<bool>(stmt.ColumnInt64(13) != 0);
    f(r);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::optional<std::vector<std::pair<std::string, std::string>>>>
ResultsReader::RunProvenance(int64_t run_id) {
  using Row = std::vector<std::pair<std::string, std::string>>;
  if (!impl_->layout.has_provenance) return std::optional<Row>();
  Stmt& stmt = impl_->run_provenance;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<Row>();
  Row row;
  int col = 0;
  for (const ColumnDef& c : kProvenance.columns) {
    if (c.name == "run_id") continue;
    row.emplace_back(std::string(c.name), stmt.ColumnText(col++));
  }
  return std::optional<Row>(std::move(row));
}

absl::Status ResultsReader::ForEachTrial(int64_t run_id,
                                         absl::FunctionRef<void(const TrialRow&)> f) {
  Stmt& stmt = impl_->trials;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  const TrialRow row(&stmt);
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool more, stmt.Step());
    if (!more) break;
    f(row);
  }
  return absl::OkStatus();
}

absl::Status ResultsReader::ForEachModuleTrial(int64_t run_id, int first_trial,
                                               absl::FunctionRef<void(const ModuleTrialRow&)> f) {
  Stmt& stmt = impl_->module_trials;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, first_trial));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    f({static_cast<int>(stmt.ColumnInt64(0)), static_cast<int>(stmt.ColumnInt64(1)),
       OptionalDouble(stmt, 2)});
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<ModuleWindowRow>> ResultsReader::ModuleWindows(int64_t run_id) {
  if (!impl_->layout.has_module_windows) return std::vector<ModuleWindowRow>();
  return RunRows<ModuleWindowRow>(impl_->module_windows, run_id, [](const Stmt& stmt) {
    return ModuleWindowRow{static_cast<int>(stmt.ColumnInt64(0)),
                           static_cast<int>(stmt.ColumnInt64(1)),
                           static_cast<int>(stmt.ColumnInt64(2)),
                           static_cast<int>(stmt.ColumnInt64(3)),
                           stmt.ColumnInt64(4),
                           OptionalDouble(stmt, 5),
                           OptionalDouble(stmt, 6)};
  });
}

absl::StatusOr<std::vector<TrialEpochRow>> ResultsReader::TrialEpochs(int64_t run_id) {
  if (!impl_->layout.has_trial_epochs) return std::vector<TrialEpochRow>();
  return RunRows<TrialEpochRow>(impl_->trial_epochs, run_id, [](const Stmt& stmt) {
    return TrialEpochRow{static_cast<int>(stmt.ColumnInt64(0)),
                         static_cast<int>(stmt.ColumnInt64(1)),
                         static_cast<int>(stmt.ColumnInt64(2)),
                         stmt.ColumnInt64(3),
                         stmt.ColumnInt64(4),
                         OptionalDouble(stmt, 5),
                         stmt.ColumnInt64(6),
                         stmt.ColumnInt64(7)};
  });
}

absl::Status ResultsReader::ForEachA21AndB(int64_t run_id,
                                           absl::FunctionRef<void(const ModuleMetricRow&)> f) {
  if (impl_->layout.a21_source.empty()) return absl::OkStatus();
  Stmt& stmt = impl_->a21_and_b;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    f({static_cast<int>(stmt.ColumnInt64(0)), static_cast<int>(stmt.ColumnInt64(1)),
       stmt.ColumnInt64(3) != 0 ? "b" : "a21", OptionalDouble(stmt, 2)});
  }
  return absl::OkStatus();
}

absl::Status ResultsReader::ForEachModuleValue(
    int64_t run_id, const std::string& metric,
    absl::FunctionRef<void(int trial, int module, std::optional<double> value)> f) {
  const bool column = metric == "responsibility" || metric == "likelihood";
  if (!column && impl_->layout.a21_source != "module_metrics") return absl::OkStatus();
  Stmt& stmt = column ? impl_->module_values : impl_->module_metric;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, std::string_view(metric)));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    f(static_cast<int>(stmt.ColumnInt64(0)), static_cast<int>(stmt.ColumnInt64(1)),
      OptionalDouble(stmt, 2));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::string>> ResultsReader::TrialMetricNames(
    const std::optional<std::string>& sweep) {
  std::vector<std::string> names;
  if (!impl_->layout.has_trial_metrics) return names;
  Stmt& stmt = impl_->trial_metric_names;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, sweep));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    names.push_back(stmt.ColumnText(0));
  }
  return names;
}

absl::Status ResultsReader::ForEachTrialMetric(int64_t run_id,
                                               const std::vector<std::string>& names,
                                               absl::FunctionRef<void(const TrialMetricRow&)> f) {
  if (!impl_->layout.has_trial_metrics || names.empty()) return absl::OkStatus();
  std::string list = "[";  // the names as a JSON array (metric names need no escaping)
  for (const std::string& n : names)
    absl::StrAppend(&list, list.size() > 1 ? "," : "", "\"", n, "\"");
  list += "]";
  Stmt& stmt = impl_->trial_metrics;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, std::string_view(list)));
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    const std::string name = stmt.ColumnText(1);
    f({static_cast<int>(stmt.ColumnInt64(0)), name, stmt.ColumnDouble(2)});
  }
  return absl::OkStatus();
}

absl::StatusOr<std::optional<int>> ResultsReader::LatestSnapshotTrial(int64_t run_id,
                                                                      const std::string& kind) {
  MMRL_RETURN_IF_ERROR(impl_->latest_snapshot.Bind(2, std::string_view(kind)));
  return MaxTrial(impl_->latest_snapshot, run_id);
}

absl::StatusOr<std::vector<int>> ResultsReader::SnapshotTrials(int64_t run_id) {
  Stmt& stmt = impl_->snapshot_trials;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  std::vector<int> trials;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    trials.push_back(static_cast<int>(stmt.ColumnInt64(0)));
  }
  return trials;
}

absl::StatusOr<std::vector<SnapshotRow>> ResultsReader::Snapshots(int64_t run_id, int trial) {
  Stmt& stmt = impl_->snapshots;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, trial));
  std::vector<SnapshotRow> rows;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    rows.push_back({static_cast<int>(stmt.ColumnInt64(0)), stmt.ColumnText(1), stmt.ColumnText(2)});
  }
  return rows;
}

absl::StatusOr<std::optional<int>> ResultsReader::LatestTraceTrial(int64_t run_id) {
  if (!impl_->layout.has_traces) return std::optional<int>();
  return MaxTrial(impl_->latest_trace, run_id);
}

absl::StatusOr<std::optional<TraceRow>> ResultsReader::Trace(int64_t run_id, int trial) {
  if (!impl_->layout.has_traces) return std::optional<TraceRow>();
  Stmt& stmt = impl_->trace;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, trial));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return std::optional<TraceRow>();
  return std::optional<TraceRow>(TraceRow{stmt.ColumnText(0), stmt.ColumnText(1)});
}

absl::StatusOr<std::vector<FinalWindowMean>> ResultsReader::FinalWindowMeans(
    const std::string& sweep) {
  Stmt& stmt = impl_->final_window_means;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(stmt.Bind(1, std::string_view(sweep)));
  std::vector<FinalWindowMean> means;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    means.push_back({stmt.ColumnText(0), stmt.ColumnDouble(1)});
  }
  if (impl_->layout.has_trial_epochs) {
    Stmt& epochs = impl_->final_epoch_means;
    ScopedReset reset_epochs(&epochs);
    MMRL_RETURN_IF_ERROR(epochs.Bind(1, std::string_view(sweep)));
    for (;;) {
      MMRL_ASSIGN_OR_RETURN(const bool row, epochs.Step());
      if (!row) break;
      means.push_back({epochs.ColumnText(0), epochs.ColumnDouble(1)});
    }
    std::sort(means.begin(), means.end(), [](const FinalWindowMean& a, const FinalWindowMean& b) {
      return a.run_key < b.run_key;
    });
  }
  return means;
}

absl::StatusOr<std::vector<BuildGroup>> ResultsReader::BuildSummary(
    const std::optional<std::string>& sweep) {
  Stmt& stmt = impl_->build_summary;
  ScopedReset reset(&stmt);
  MMRL_RETURN_IF_ERROR(BindOptional(stmt, sweep));
  std::vector<BuildGroup> groups;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    BuildGroup& g = groups.emplace_back();
    g.known = stmt.ColumnInt64(0) != 0;
    g.version = stmt.ColumnText(1);
    g.git_commit = stmt.ColumnText(2);
    g.git_dirty = stmt.ColumnInt64(3) != 0;
    int col = 4;
    for (std::string* text : {&g.diff_hash, &g.compiler, &g.flags, &g.eigen, &g.tbb, &g.protobuf,
                              &g.grpc, &g.sqlite, &g.fingerprint}) {
      *text = stmt.ColumnText(col++);
    }
    g.runs = stmt.ColumnInt64(col++);
    g.hosts = stmt.ColumnInt64(col);
  }
  return groups;
}

absl::StatusOr<ResultsReader::TrialScan> ResultsReader::ScanTrials() {
  MMRL_ASSIGN_OR_RETURN(Stmt stmt,
                        impl_->db.Prepare("SELECT count(*), sum(steps) FROM trials", false));
  MMRL_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  TrialScan scan;
  if (row) {
    scan.rows = stmt.ColumnInt64(0);
    scan.steps = stmt.ColumnInt64(1);
  }
  return scan;
}

}  // namespace mmrl::store
