#include "server/store/results_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <memory>
#include <string_view>
#include <unordered_set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "base/status_macros.h"
#include "server/store/schema.h"
#include "server/store/sqlite.h"
#include "server/store/tables.h"
#include "server/store/wal_checkpointer.h"

namespace mmrl::store {
namespace {

// How long a write waits for another connection's write lock, in ms.
constexpr int kBusyTimeoutMs = 5000;

// Debian's Abseil is built with its own absl::string_view (not std's), so
// std::string_view has to be adapted before it goes into absl::StrCat.
absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }

// ---- Validation (before any transaction) -----------------------------------

bool IsRunStatus(std::string_view status) {
  return status == "pending" || status == "running" || status == "done" || status == "failed" ||
         status == "cancelled";
}

absl::Status ValidatePlan(const PlannedRun& plan) {
  if (plan.seed > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    return absl::InvalidArgumentError(absl::StrCat("run '", plan.run_key, "': seed ", plan.seed,
                                                   " does not fit an SQLite INTEGER (must be < "
                                                   "2^63)"));
  }
  if (plan.trials < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("run '", plan.run_key, "': requested trials must be >= 1, got ", plan.trials));
  }
  return absl::OkStatus();
}

// The trials a result holds: its trials, or (a run recorded as epochs) the
// last trial of its epochs.
size_t ResultTrials(const RunResult& result) {
  if (result.epochs.empty()) return result.trials.size();
  return static_cast<size_t>(std::max(0, result.epochs.back().last_trial));
}

// A run recorded as epochs: its epochs cover trials 1..n, one after the
// other, each with rows of ascending conditions whose counts add up to its
// trials, and it carries its last trial alone.
absl::Status ValidateEpochs(const RunResult& result, std::string_view what) {
  int next = 1;  // the first trial of the next epoch
  size_t k = 0;
  while (k < result.epochs.size()) {
    const TrialEpoch& head = result.epochs[k];
    if (head.first_trial != next || head.last_trial < head.first_trial) {
      return absl::InvalidArgumentError(
          absl::StrCat(Sv(what), ": epoch ", head.first_trial, "..", head.last_trial,
                       " does not follow the epochs before it (due: from trial ", next, ")"));
    }
    int64_t count = 0;
    int condition = -1;
    for (; k < result.epochs.size() && result.epochs[k].first_trial == head.first_trial; ++k) {
      const TrialEpoch& e = result.epochs[k];
      if (e.last_trial != head.last_trial || e.condition <= condition || e.trials < 1 ||
          e.steps < 0 || e.terminated < 0 || e.terminated > e.trials || e.reward_trials < 0 ||
          e.reward_trials > e.trials) {
        return absl::InvalidArgumentError(absl::StrCat(
            Sv(what), ": epoch ", e.first_trial, "..", e.last_trial, " condition ", e.condition,
            " is malformed (", e.trials, " trials, ", e.steps, " steps, ", e.terminated,
            " terminated, ", e.reward_trials, " rewards; conditions ascending once each)"));
      }
      condition = e.condition;
      count += e.trials;
    }
    if (count != head.last_trial - head.first_trial + 1) {
      return absl::InvalidArgumentError(absl::StrCat(Sv(what), ": epoch ", head.first_trial, "..",
                                                     head.last_trial, " counts ", count,
                                                     " trials over its conditions"));
    }
    next = head.last_trial + 1;
  }
  if (result.trials.size() != 1 || result.trials.front().trial != next - 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(Sv(what), ": a run recorded as epochs carries its last trial (", next - 1,
                     ") alone, got ", result.trials.size(), " trials"));
  }
  return absl::OkStatus();
}

// Checks what can be checked without the database; `what` names the run in
// messages.
absl::Status ValidateResult(const RunResult& result, std::string_view what) {
  if (!result.epochs.empty()) MMRL_RETURN_IF_ERROR(ValidateEpochs(result, what));
  const size_t n = ResultTrials(result);
  const size_t first = n + 1 - result.trials.size();  // 1, or n for the carrier alone
  for (size_t k = 0; k < result.trials.size(); ++k) {
    const TrialMetrics& t = result.trials[k];
    if (t.trial < 0 || static_cast<size_t>(t.trial) != k + first) {
      return absl::InvalidArgumentError(
          absl::StrCat(Sv(what), ": trials must be numbered 1..n in order, but entry ", k,
                       " holds trial ", t.trial, " (expected ", k + first, ")"));
    }
    if (!t.trace_columns.empty() && t.trace.size() % t.trace_columns.size() != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(Sv(what), ": trial ", t.trial, " has a ragged trace"));
    }
    const size_t cells = t.window_responsibility.size();
    if (t.window_first > t.trial || t.window_first < 0 ||
        (t.window_first > 0 &&
         (t.window_trials.empty() || cells % t.window_trials.size() != 0 ||
          (!t.window_likelihood.empty() && t.window_likelihood.size() != cells)))) {
      return absl::InvalidArgumentError(
          absl::StrCat(Sv(what), ": trial ", t.trial, " has a malformed module window (from trial ",
                       t.window_first, ", ", t.window_trials.size(), " conditions, ", cells,
                       " responsibilities, ", t.window_likelihood.size(), " likelihoods)"));
    }
    if (t.likelihood.size() > t.responsibility.size()) {
      return absl::InvalidArgumentError(absl::StrCat(Sv(what), ": trial ", t.trial, " has ",
                                                     t.likelihood.size(), " likelihoods but only ",
                                                     t.responsibility.size(), " responsibilities"));
    }
  }
  for (const ModuleSnapshot& s : result.snapshots) {
    if (s.trial < 0 || static_cast<size_t>(s.trial) > n || s.module < 0 || s.kind.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          Sv(what), ": invalid snapshot (trial ", s.trial, ", module ", s.module, ", kind '",
          s.kind, "'); need 0 <= trial <= ", n, ", module >= 0 and a non-empty kind"));
    }
  }
  return absl::OkStatus();
}

// Writes `values` as a JSON array into *out: each finite value as "%.17g"
// (std::to_chars with precision 17 is exactly that, in the "C" locale whatever
// the process locale), so that strtod gives back the same bits; a NaN or an
// infinity, which JSON cannot hold, as null.
void FormatJsonArray(std::span<const double> values, std::string* out) {
  out->clear();
  out->push_back('[');
  char buffer[32];
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out->push_back(',');
    const double v = values[i];
    if (!std::isfinite(v)) {
      out->append("null");
      continue;
    }
    const std::to_chars_result r =
        std::to_chars(buffer, buffer + sizeof(buffer), v, std::chars_format::general, 17);
    out->append(buffer, r.ptr);
  }
  out->push_back(']');
}

// ---- Bulk inserts ------------------------------------------------------------
//
// The trials and module_trials rows are most of what a store writes. They go
// in through multi-row INSERTs of kRowsPerInsert rows, (?1, ...), (?1, ...),
// with ?1 the run id: one statement execution per kRowsPerInsert rows, so that
// SQLite's per-execution cost (opening and closing cursors, VDBE setup) is
// paid once per group rather than once per row.
//
// They are INSERT OR FAIL: a multi-row INSERT OR ABORT (the default) keeps a
// statement journal to undo its own earlier rows on a failure, a copy of
// every page it touches; under the writer's per-op savepoint (RunBatch) those
// copies pile up until the op ends and spill to a temporary file. OR FAIL
// needs no statement journal, and loses nothing: any failure fails the whole
// write, whose transaction (or savepoint) rolls back every row of it.

constexpr size_t kRowsPerInsert = 64;

// Binds a statement's parameters in order, from `first` on, and keeps the
// first failure: one check per group of rows rather than one per value.
class Params {
 public:
  Params(Stmt& stmt, int first) : stmt_(&stmt), next_(first) {}

  void Int(int64_t v) { Note(sqlite3_bind_int64(stmt_->get(), next_, v)); }
  void Double(double v) { Note(sqlite3_bind_double(stmt_->get(), next_, v)); }  // NaN: NULL
  void Null() { Note(sqlite3_bind_null(stmt_->get(), next_)); }
  void Text(std::string_view v) {
    Note(sqlite3_bind_text(stmt_->get(), next_, v.data(), static_cast<int>(v.size()),
                           SQLITE_TRANSIENT));
  }
  // Not copied: `v` must stay valid until the statement has run. Every
  // execution binds all of its parameters after ?1 anew, so a pointer left
  // behind by an earlier one is never read.
  void StaticText(std::string_view v) {
    Note(sqlite3_bind_text(stmt_->get(), next_, v.data(), static_cast<int>(v.size()),
                           SQLITE_STATIC));
  }

  absl::Status status() const {
    if (rc_ == SQLITE_OK) return absl::OkStatus();
    return SqliteError(
        sqlite3_db_handle(stmt_->get()), rc_,
        absl::StrCat("bind parameter ", failed_, " of '", Sv(stmt_->sql().substr(0, 200)), "'"));
  }

 private:
  void Note(int rc) {
    if (rc != SQLITE_OK && rc_ == SQLITE_OK) {
      rc_ = rc;
      failed_ = next_;
    }
    ++next_;
  }

  Stmt* stmt_;
  int next_;
  int rc_ = SQLITE_OK;
  int failed_ = 0;
};

// Rows of one table in the order they come: kRowsPerInsert per execution of
// `many` (?1 the run id, then each row's columns) while a whole group is
// left, the last total % kRowsPerInsert through `one`. Bind a row's values
// after ?1 into Next(), then call Done().
class GroupedRows {
 public:
  GroupedRows(Stmt& many, Stmt& one, size_t total)
      : many_(&many),
        one_(&one),
        bulk_(total - total % kRowsPerInsert),
        group_(many, 2),
        single_(one, 2) {}

  Params& Next() {
    if (row_ < bulk_) return group_;
    single_ = Params(*one_, 2);
    return single_;
  }

  absl::Status Done() {
    if (row_++ < bulk_) {
      if (row_ % kRowsPerInsert != 0) return absl::OkStatus();
      MMRL_RETURN_IF_ERROR(group_.status());
      group_ = Params(*many_, 2);
      return many_->Run();
    }
    MMRL_RETURN_IF_ERROR(single_.status());
    return one_->Run();
  }

 private:
  Stmt* many_;
  Stmt* one_;
  size_t bulk_;
  size_t row_ = 0;
  Params group_, single_;
};

// The trials columns after condition hold named per-trial scalars of the same
// name (tables.h), NULL when a trial has none (v3: upright_time); the other
// scalars go to trial_metrics.
static_assert(ColumnIndex(kTrials, "condition") == kFirstTrialScalar - 1);

// "2026-12-18T01:02:03.456Z" (the format of the other timestamps, UTC), or ""
// for 0 (not measured).
std::string IsoMillis(int64_t unix_ms) {
  if (unix_ms <= 0) return "";
  const time_t seconds = static_cast<time_t>(unix_ms / 1000);
  struct tm utc;
  gmtime_r(&seconds, &utc);
  char buf[96];  // room for any int the compiler can imagine
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>(unix_ms % 1000));
  return buf;
}

bool IsTrialsColumn(const NamedValue& v) {
  for (const ColumnDef& c : kTrialScalarColumns) {
    if (c.name == v.name) return true;
  }
  return false;
}

// The columns after run_id (?1), in the order tables.h declares them: trial,
// steps, reward, terminated, condition, then the scalar columns.
static_assert(ColumnIndex(kTrials, "trial") == 1 && ColumnIndex(kTrials, "steps") == 2 &&
              ColumnIndex(kTrials, "reward") == 3 && ColumnIndex(kTrials, "terminated") == 4);
void BindTrialRow(const TrialMetrics& t, Params& p) {
  p.Int(t.trial);
  p.Int(t.steps);
  p.Double(t.reward);
  p.Int(t.terminated ? 1 : 0);
  p.Int(t.condition);
  for (const ColumnDef& c : kTrialScalarColumns) {
    const NamedValue* value = nullptr;  // the last of that name
    for (const NamedValue& v : t.scalars) {
      if (c.name == v.name) value = &v;
    }
    if (value != nullptr) {
      p.Double(value->value);
    } else {
      p.Null();
    }
  }
}

// trial, module, responsibility, likelihood (NULL if the agent reports none).
static_assert(ColumnIndex(kModuleTrials, "likelihood") == 4 && kModuleTrials.columns.size() == 5);
void BindModuleRow(const TrialMetrics& t, size_t m, Params& p) {
  p.Int(t.trial);
  p.Int(static_cast<int64_t>(m));
  p.Double(t.responsibility[m]);
  if (m < t.likelihood.size()) {
    p.Double(t.likelihood[m]);
  } else {
    p.Null();
  }
}

// A run's module_trials rows, when every trial has the same number of
// modules, go in per trial rather than per row: the trial number is bound
// once for its `modules` rows and the module index is a literal, (?1, ?2, 0,
// ?3, ?4), (?1, ?2, 1, ?5, ?6), ...: 2 + 1/modules parameters per row rather
// than 4. The rows stored are the same (an integer literal and a bound
// integer are the same value).
constexpr size_t kModuleRowsPerInsert = 256;
constexpr size_t kMaxGroupModules = 256;  // more modules: rows in groups of kRowsPerInsert

static_assert(ColumnIndex(kModuleTrials, "module") == 2);
std::string ModuleGroupSql(size_t modules, size_t trials) {
  std::string sql = absl::StrCat("INSERT OR FAIL INTO ", Sv(kModuleTrials.name), "(",
                                 ColumnList(kModuleTrials), ") VALUES");
  size_t next = 2;
  for (size_t t = 0; t < trials; ++t) {
    const size_t trial = next++;
    for (size_t m = 0; m < modules; ++m) {
      absl::StrAppend(&sql, t == 0 && m == 0 ? "" : ",", "(?1, ?", trial, ", ", m, ", ?", next,
                      ", ?", next + 1, ")");
      next += 2;
    }
  }
  return sql;
}

// One trial of ModuleGroupSql: its number, then each module's responsibility
// and likelihood (NULL if the agent reports none).
void BindModuleGroup(const TrialMetrics& t, Params& p) {
  p.Int(t.trial);
  for (size_t m = 0; m < t.responsibility.size(); ++m) {
    p.Double(t.responsibility[m]);
    if (m < t.likelihood.size()) {
      p.Double(t.likelihood[m]);
    } else {
      p.Null();
    }
  }
}

}  // namespace

// ---- Impl ------------------------------------------------------------------

struct ResultsStore::Impl {
  // Declared first, destroyed last: every statement is finalized before the
  // connection closes.
  Db db;

  Stmt find_sweep;          // ?1 name -> sweep_id, spec
  Stmt grow_sweep;          // ?1 sweep_id, ?2 new spec, ?3 stored spec
  Stmt insert_sweep;        // ?1 name, ?2 spec
  Stmt sweep_exists;        // ?1 sweep_id
  Stmt insert_pending_run;  // ?1 sweep_id, ?2..?7 plan, ?8 identity
  Stmt insert_done_run;     // ?1..?6 plan, ?7 identity
  Stmt find_identity;       // ?1 identity -> run_id, config, status
  Stmt insert_sweep_run;    // ?1 sweep_id, ?2 run_key, ?3 run_id
  Stmt run_state;           // ?1 run_id -> status, trials, attempts, earlier rounds' attempts
  Stmt mark_done;           // ?1 run_id
  Stmt mark_failed;         // ?1 run_id, ?2 error
  Stmt insert_trial;   // ?1 run_id, ?2 trial, ?3 steps, ?4 reward, ?5 terminated, ?6 condition,
                       // ?7 upright_time
  Stmt insert_trials;  // kRowsPerInsert rows of insert_trial: ?1 run_id, then 6 per row
  Stmt insert_module_trial;    // ?1 run_id, ?2 trial, ?3 module, ?4 responsibility, ?5 likelihood
  Stmt insert_module_trials;   // kRowsPerInsert rows of insert_module_trial: ?1, then 4 per row
  Stmt insert_snapshot;        // ?1 run_id, ?2 trial, ?3 module, ?4 kind, ?5 data
  Stmt insert_trial_metric;    // ?1 run_id, ?2 trial, ?3 name, ?4 value
  Stmt insert_trial_metrics;   // kRowsPerInsert rows of insert_trial_metric: ?1, then 3 per row
  Stmt insert_module_metric;   // ?1 run_id, ?2 trial, ?3 module, ?4 name, ?5 value
  Stmt insert_module_metrics;  // kRowsPerInsert rows of insert_module_metric: ?1, then 4 per row
  Stmt insert_trace;           // ?1 run_id, ?2 trial, ?3 columns, ?4 data
  Stmt insert_module_window;   // ?1 run_id, ?2 first, ?3 last, ?4 module, ?5 condition, ?6 trials,
                               // ?7 responsibility, ?8 likelihood
  Stmt insert_provenance;      // every column of kProvenance, in order
  Stmt insert_trial_epoch;     // every column of kTrialEpochs, in order
  Stmt insert_trial_epochs;    // kRowsPerInsert rows of them
  Stmt list_runs;              // ?1 sweep_id
  Stmt list_runs_with_status;  // ?1 sweep_id, ?2 status
  Stmt list_sweeps;
  Stmt record_lease;  // ?1 run_id, ?2 epoch
  Stmt requeue_run;   // ?1 run_id, ?2 attempts
  Stmt requeue_running;
  Stmt cancel_runs;      // ?1 sweep_id
  Stmt sweep_binding;    // ?1 sweep_id
  Stmt insert_retry;     // ?1 run_id, ?2 command: the run's current state as a retries row
  Stmt requeue_retried;  // ?1 run_id

  std::string json;  // scratch buffer for snapshot data

  // The module_trials INSERTs of a run whose every trial has `modules` rows
  // (ModuleGroupSql), prepared when a run first needs them.
  struct ModuleGroup {
    size_t trials = 0;  // trials per execution of `many`
    Stmt many;          // `trials` trials
    Stmt one;           // one trial
  };
  std::map<size_t, std::unique_ptr<ModuleGroup>> module_groups;  // by module count
  // The statements for `modules`, with ?1 bound to `run_id`.
  absl::StatusOr<ModuleGroup*> ModuleGroupFor(size_t modules, int64_t run_id);
  absl::Status InsertModuleRows(std::span<const TrialMetrics> trials);

  absl::Status PrepareStatements();
  absl::Status BindPlan(Stmt& stmt, int first, const PlannedRun& plan);
  // The stored run of this configuration and seed (runs.identity), if any.
  struct StoredRun {
    int64_t run_id = 0;
    std::string status;
  };
  absl::StatusOr<std::optional<StoredRun>> FindIdentity(const std::string& identity,
                                                        const std::string& config_json);
  // Links `runs` to sweep `sweep_id` under their run keys: a run of a stored
  // identity is linked, any other is inserted as pending first.
  absl::Status PlanRuns(int64_t sweep_id, std::span<const PlannedRun> runs);
  absl::Status InsertResults(int64_t run_id, const RunResult& result);
  // The module_windows rows of the window that ends with trial `t`.
  absl::Status InsertModuleWindow(const TrialMetrics& t);
  // The run's provenance row (none when result.provenance.process is null).
  absl::Status InsertProvenance(int64_t run_id, const RunProvenance& p, int64_t attempt);
  struct RunStateRow {
    std::string status;
    int64_t trials = 0;    // requested
    int64_t attempts = 0;  // expired leases
    int64_t earlier = 0;   // expired leases of its earlier rounds (retries)
  };
  // Status, requested trials and attempts of a run; NOT_FOUND if there is none.
  absl::StatusOr<RunStateRow> RunState(int64_t run_id);
};

absl::Status ResultsStore::Impl::PrepareStatements() {
  // A sweep's runs (sweep_runs: its own run keys) with their stored columns.
  static constexpr char kRunRowColumns[] =
      "r.run_id, sr.sweep_id, sr.run_key, r.experiment, r.agent, r.seed, r.trials, r.config, "
      "r.status, r.error, r.lease_epoch, r.attempts FROM sweep_runs sr JOIN runs r ON r.run_id = "
      "sr.run_id WHERE sr.sweep_id = ?1";
  const struct {
    Stmt* stmt;
    std::string sql;
  } statements[] = {
      {&find_sweep, "SELECT sweep_id, spec FROM sweeps WHERE name = ?1"},
      {&grow_sweep, "UPDATE sweeps SET spec = ?2 WHERE sweep_id = ?1 AND spec = ?3"},
      {&insert_sweep, "INSERT INTO sweeps(name, spec) VALUES(?1, ?2)"},
      {&sweep_exists, "SELECT 1 FROM sweeps WHERE sweep_id = ?1"},
      {&insert_pending_run,
       "INSERT INTO runs(sweep_id, run_key, experiment, agent, seed, trials, config, status, "
       "identity) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, 'pending', ?8)"},
      {&insert_done_run,
       "INSERT INTO runs(sweep_id, run_key, experiment, agent, seed, trials, config, status, "
       "finished_at, identity) VALUES(NULL, ?1, ?2, ?3, ?4, ?5, ?6, 'done', "
       "strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), ?7)"},
      {&find_identity, "SELECT run_id, config, status FROM runs WHERE identity = ?1"},
      {&insert_sweep_run, "INSERT INTO sweep_runs(sweep_id, run_key, run_id) VALUES(?1, ?2, ?3)"},
      {&run_state,
       "SELECT status, trials, attempts, "
       "(SELECT COALESCE(SUM(attempts), 0) FROM retries WHERE run_id = ?1) "
       "FROM runs WHERE run_id = ?1"},
      {&mark_done,
       "UPDATE runs SET status = 'done', error = NULL, "
       "finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE run_id = ?1"},
      {&mark_failed,
       "UPDATE runs SET status = 'failed', error = ?2, "
       "finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE run_id = ?1"},
      // The result rows: every column, in the order tables.h declares them.
      {&insert_trial, InsertSql(kTrials)},
      {&insert_trial_metric, InsertSql(kTrialMetrics)},
      {&insert_module_metric, InsertSql(kModuleMetrics)},
      {&insert_trial_metrics,
       InsertSql(kTrialMetrics, static_cast<int>(kRowsPerInsert), "INSERT OR FAIL")},
      {&insert_module_metrics,
       InsertSql(kModuleMetrics, static_cast<int>(kRowsPerInsert), "INSERT OR FAIL")},
      {&insert_trace, InsertSql(kTraces)},
      {&insert_module_window, InsertSql(kModuleWindows)},
      {&insert_provenance, InsertSql(kProvenance)},
      {&insert_trial_epoch, InsertSql(kTrialEpochs)},
      {&insert_trial_epochs,
       InsertSql(kTrialEpochs, static_cast<int>(kRowsPerInsert), "INSERT OR FAIL")},
      {&insert_trials, InsertSql(kTrials, static_cast<int>(kRowsPerInsert), "INSERT OR FAIL")},
      {&insert_module_trial, InsertSql(kModuleTrials)},
      {&insert_module_trials,
       InsertSql(kModuleTrials, static_cast<int>(kRowsPerInsert), "INSERT OR FAIL")},
      {&insert_snapshot, InsertSql(kSnapshots)},
      {&list_runs, absl::StrCat("SELECT ", kRunRowColumns, " ORDER BY r.run_id, sr.run_key")},
      {&list_runs_with_status,
       absl::StrCat("SELECT ", kRunRowColumns, " AND r.status = ?2 ORDER BY r.run_id, sr.run_key")},
      {&list_sweeps, "SELECT sweep_id, name, spec FROM sweeps ORDER BY sweep_id"},
      {&record_lease,
       "UPDATE runs SET status = 'running', lease_epoch = ?2 "
       "WHERE run_id = ?1 AND status IN ('pending', 'running')"},
      {&requeue_run,
       "UPDATE runs SET status = 'pending', attempts = ?2 "
       "WHERE run_id = ?1 AND status IN ('pending', 'running')"},
      {&requeue_running, "UPDATE runs SET status = 'pending' WHERE status = 'running'"},
      {&sweep_binding,
       "SELECT p.version, p.git_commit, p.git_dirty, p.diff_hash, p.fingerprint FROM provenance p "
       "JOIN sweep_runs sr ON sr.run_id = p.run_id WHERE sr.sweep_id = ?1 AND p.fingerprint <> '' "
       "ORDER BY p.started_at, p.run_id LIMIT 1"},
      {&insert_retry,
       "INSERT INTO retries(run_id, retry, command, status, attempts, error, finished_at) "
       "SELECT run_id, 1 + (SELECT COUNT(*) FROM retries WHERE run_id = ?1), ?2, status, "
       "attempts, error, finished_at FROM runs WHERE run_id = ?1"},
      {&requeue_retried,
       "UPDATE runs SET status = 'pending', attempts = 0, error = NULL, finished_at = NULL "
       "WHERE run_id = ?1"},
      {&cancel_runs,
       "UPDATE runs SET status = 'cancelled', "
       "finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
       "WHERE run_id IN (SELECT run_id FROM sweep_runs WHERE sweep_id = ?1) "
       "AND status IN ('pending', 'running')"},
  };
  for (const auto& s : statements) {
    MMRL_ASSIGN_OR_RETURN(*s.stmt, db.Prepare(s.sql));
  }
  return absl::OkStatus();
}

absl::Status ResultsStore::Impl::BindPlan(Stmt& stmt, int first, const PlannedRun& plan) {
  MMRL_RETURN_IF_ERROR(stmt.Bind(first, std::string_view(plan.run_key)));
  MMRL_RETURN_IF_ERROR(stmt.Bind(first + 1, std::string_view(plan.experiment)));
  MMRL_RETURN_IF_ERROR(stmt.Bind(first + 2, std::string_view(plan.agent)));
  MMRL_RETURN_IF_ERROR(stmt.Bind(first + 3, static_cast<int64_t>(plan.seed)));  // validated
  MMRL_RETURN_IF_ERROR(stmt.Bind(first + 4, plan.trials));
  return stmt.Bind(first + 5, std::string_view(plan.config_json));
}

absl::StatusOr<std::optional<ResultsStore::Impl::StoredRun>> ResultsStore::Impl::FindIdentity(
    const std::string& identity, const std::string& config_json) {
  ScopedReset reset(&find_identity);
  MMRL_RETURN_IF_ERROR(find_identity.Bind(1, std::string_view(identity)));
  MMRL_ASSIGN_OR_RETURN(const bool found, find_identity.Step());
  if (!found) return std::optional<StoredRun>();
  if (find_identity.ColumnText(1) != config_json) {
    // Two configurations with one FNV-1a 64 hash: never seen; refuse rather
    // than merge two different runs.
    return absl::InternalError(absl::StrCat(
        "run ", find_identity.ColumnInt64(0), " has identity ", identity,
        " but another configuration (a hash collision); plan this run in another database"));
  }
  return std::make_optional(StoredRun{find_identity.ColumnInt64(0), find_identity.ColumnText(2)});
}

absl::Status ResultsStore::Impl::PlanRuns(int64_t sweep_id, std::span<const PlannedRun> runs) {
  MMRL_RETURN_IF_ERROR(insert_pending_run.Bind(1, sweep_id));
  MMRL_RETURN_IF_ERROR(insert_sweep_run.Bind(1, sweep_id));
  for (const PlannedRun& run : runs) {
    const std::string identity = RunIdentity(run.config_json);
    MMRL_ASSIGN_OR_RETURN(const std::optional<StoredRun> stored,
                          FindIdentity(identity, run.config_json));
    int64_t run_id = 0;
    if (stored) {
      run_id = stored->run_id;  // planned before, by this sweep or another: referred to
    } else {
      MMRL_RETURN_IF_ERROR(BindPlan(insert_pending_run, 2, run));
      MMRL_RETURN_IF_ERROR(insert_pending_run.Bind(8, std::string_view(identity)));
      MMRL_RETURN_IF_ERROR(insert_pending_run.Run());
      run_id = db.LastInsertRowid();
    }
    MMRL_RETURN_IF_ERROR(insert_sweep_run.Bind(2, std::string_view(run.run_key)));
    MMRL_RETURN_IF_ERROR(insert_sweep_run.Bind(3, run_id));
    MMRL_RETURN_IF_ERROR(insert_sweep_run.Run());
  }
  return absl::OkStatus();
}

absl::Status ResultsStore::Impl::InsertResults(int64_t run_id, const RunResult& result) {
  // Bindings survive a reset: the run id (?1 of every statement) is bound once.
  for (Stmt* stmt : {&insert_trial, &insert_trials, &insert_module_trial, &insert_module_trials,
                     &insert_trial_epoch, &insert_trial_epochs, &insert_snapshot,
                     &insert_trial_metric, &insert_trial_metrics, &insert_module_metric,
                     &insert_module_metrics, &insert_trace, &insert_module_window}) {
    MMRL_RETURN_IF_ERROR(stmt->Bind(1, run_id));
  }
  const std::span<const TrialMetrics> trials(result.trials);

  // A run recorded as epochs: its trial_epochs rows, and no trials row (its
  // one trial carries the final window's reduction only).
  // kRowsPerInsert rows per execution, as the trials rows (a run of 5000
  // trials in epochs of 200 over 4 conditions has 100: 1.5 us each, one by
  // one, was half the writer's CPU over Figure 2).
  const bool epochs = !result.epochs.empty();
  GroupedRows epoch_rows(insert_trial_epochs, insert_trial_epoch, result.epochs.size());
  for (const TrialEpoch& e : result.epochs) {
    Params& p = epoch_rows.Next();
    p.Int(e.first_trial);
    p.Int(e.last_trial);
    p.Int(e.condition);
    p.Int(e.trials);
    p.Int(e.steps);
    p.Double(e.reward);
    p.Int(e.reward_trials);
    p.Int(e.terminated);
    MMRL_RETURN_IF_ERROR(epoch_rows.Done());
  }

  // The trials rows: kRowsPerInsert per execution, the rest one by one.
  size_t next = epochs ? trials.size() : 0;
  for (; next + kRowsPerInsert <= trials.size(); next += kRowsPerInsert) {
    Params p(insert_trials, 2);
    for (size_t i = next; i < next + kRowsPerInsert; ++i) BindTrialRow(trials[i], p);
    MMRL_RETURN_IF_ERROR(p.status());
    MMRL_RETURN_IF_ERROR(insert_trials.Run());
  }
  for (; next < trials.size(); ++next) {
    Params p(insert_trial, 2);
    BindTrialRow(trials[next], p);
    MMRL_RETURN_IF_ERROR(p.status());
    MMRL_RETURN_IF_ERROR(insert_trial.Run());
  }

  // The module_trials rows: through the statements of the run's module count
  // when every trial has as many modules (the agents' rows), else in groups
  // of kRowsPerInsert rows.
  const size_t modules = trials.empty() ? 0 : trials.front().responsibility.size();
  bool uniform = modules > 0 && modules <= kMaxGroupModules;
  for (const TrialMetrics& t : trials) uniform = uniform && t.responsibility.size() == modules;
  if (uniform) {
    MMRL_ASSIGN_OR_RETURN(ModuleGroup * group, ModuleGroupFor(modules, run_id));
    size_t k = 0;
    for (; k + group->trials <= trials.size(); k += group->trials) {
      Params p(group->many, 2);
      for (size_t i = k; i < k + group->trials; ++i) BindModuleGroup(trials[i], p);
      MMRL_RETURN_IF_ERROR(p.status());
      MMRL_RETURN_IF_ERROR(group->many.Run());
    }
    for (; k < trials.size(); ++k) {
      Params p(group->one, 2);
      BindModuleGroup(trials[k], p);
      MMRL_RETURN_IF_ERROR(p.status());
      MMRL_RETURN_IF_ERROR(group->one.Run());
    }
  } else {
    MMRL_RETURN_IF_ERROR(InsertModuleRows(trials));
  }

  // The named scalars, kRowsPerInsert rows per execution while a whole group
  // is left, as the module rows.
  size_t named = 0, module_named = 0;
  for (const TrialMetrics& t : trials) {
    for (const NamedValue& v : t.scalars) named += IsTrialsColumn(v) ? 0 : 1;
    for (const std::vector<NamedValue>& values : t.module_scalars) module_named += values.size();
  }
  GroupedRows trial_metric_rows(insert_trial_metrics, insert_trial_metric, named);
  GroupedRows module_metric_rows(insert_module_metrics, insert_module_metric, module_named);
  for (const TrialMetrics& t : trials) {
    for (const NamedValue& v : t.scalars) {
      if (IsTrialsColumn(v)) continue;  // written to its column of trials
      Params& p = trial_metric_rows.Next();
      p.Int(t.trial);
      p.StaticText(v.name);
      p.Double(v.value);
      MMRL_RETURN_IF_ERROR(trial_metric_rows.Done());
    }
  }
  for (const TrialMetrics& t : trials) {
    for (size_t m = 0; m < t.module_scalars.size(); ++m) {
      for (const NamedValue& v : t.module_scalars[m]) {
        Params& p = module_metric_rows.Next();
        p.Int(t.trial);
        p.Int(static_cast<int64_t>(m));
        p.StaticText(v.name);
        p.Double(v.value);
        MMRL_RETURN_IF_ERROR(module_metric_rows.Done());
      }
    }
  }

  // The rarer rows (traces, snapshots), one by one.
  for (const TrialMetrics& t : trials) {
    if (!t.trace_columns.empty()) {
      std::string columns = "[";
      for (size_t c = 0; c < t.trace_columns.size(); ++c) {
        if (c > 0) columns += ',';
        absl::StrAppend(&columns, "\"", t.trace_columns[c], "\"");  // names are identifiers
      }
      columns += ']';
      FormatJsonArray(t.trace, &json);
      MMRL_RETURN_IF_ERROR(insert_trace.Bind(2, t.trial));
      MMRL_RETURN_IF_ERROR(insert_trace.Bind(3, std::string_view(columns)));
      MMRL_RETURN_IF_ERROR(insert_trace.Bind(4, std::string_view(json)));
      MMRL_RETURN_IF_ERROR(insert_trace.Run());
    }
    if (t.window_first > 0) MMRL_RETURN_IF_ERROR(InsertModuleWindow(t));
  }
  for (const ModuleSnapshot& s : result.snapshots) {
    FormatJsonArray(s.values, &json);
    MMRL_RETURN_IF_ERROR(insert_snapshot.Bind(2, s.trial));
    MMRL_RETURN_IF_ERROR(insert_snapshot.Bind(3, s.module));
    MMRL_RETURN_IF_ERROR(insert_snapshot.Bind(4, std::string_view(s.kind)));
    MMRL_RETURN_IF_ERROR(insert_snapshot.Bind(5, std::string_view(json)));
    MMRL_RETURN_IF_ERROR(insert_snapshot.Run());
  }
  return absl::OkStatus();
}

absl::Status ResultsStore::Impl::InsertModuleRows(std::span<const TrialMetrics> trials) {
  // In order: kRowsPerInsert per execution while a whole group is left, the
  // last total % kRowsPerInsert one by one.
  size_t total = 0;
  for (const TrialMetrics& t : trials) total += t.responsibility.size();
  const size_t bulk = total - total % kRowsPerInsert;
  size_t row = 0;
  Params many(insert_module_trials, 2);
  for (const TrialMetrics& t : trials) {
    for (size_t m = 0; m < t.responsibility.size(); ++m) {
      if (row++ < bulk) {
        BindModuleRow(t, m, many);
        if (row % kRowsPerInsert != 0) continue;
        MMRL_RETURN_IF_ERROR(many.status());
        MMRL_RETURN_IF_ERROR(insert_module_trials.Run());
        many = Params(insert_module_trials, 2);
      } else {
        Params one(insert_module_trial, 2);
        BindModuleRow(t, m, one);
        MMRL_RETURN_IF_ERROR(one.status());
        MMRL_RETURN_IF_ERROR(insert_module_trial.Run());
      }
    }
  }
  return absl::OkStatus();
}

static_assert(ColumnIndex(kTrialEpochs, "terminated") == 8 && kTrialEpochs.columns.size() == 9);
static_assert(ColumnIndex(kModuleWindows, "likelihood") == 7 && kModuleWindows.columns.size() == 8);
absl::Status ResultsStore::Impl::InsertModuleWindow(const TrialMetrics& t) {
  const size_t conditions = t.window_trials.size();
  if (conditions == 0) return absl::OkStatus();
  const size_t modules = t.window_responsibility.size() / conditions;
  Stmt& stmt = insert_module_window;
  MMRL_RETURN_IF_ERROR(stmt.Bind(2, t.window_first));
  MMRL_RETURN_IF_ERROR(stmt.Bind(3, t.trial));
  for (size_t i = 0; i < modules; ++i) {
    MMRL_RETURN_IF_ERROR(stmt.Bind(4, static_cast<int64_t>(i)));
    for (size_t c = 0; c < conditions; ++c) {
      const size_t cell = i * conditions + c;
      const bool any = t.window_trials[c] > 0;
      MMRL_RETURN_IF_ERROR(stmt.Bind(5, static_cast<int64_t>(c)));
      MMRL_RETURN_IF_ERROR(stmt.Bind(6, static_cast<int64_t>(t.window_trials[c])));
      if (any) {
        MMRL_RETURN_IF_ERROR(stmt.Bind(7, t.window_responsibility[cell]));
      } else {
        MMRL_RETURN_IF_ERROR(stmt.BindNull(7));
      }
      if (any && cell < t.window_likelihood.size()) {
        MMRL_RETURN_IF_ERROR(stmt.Bind(8, t.window_likelihood[cell]));
      } else {
        MMRL_RETURN_IF_ERROR(stmt.BindNull(8));
      }
      MMRL_RETURN_IF_ERROR(stmt.Run());
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<ResultsStore::Impl::ModuleGroup*> ResultsStore::Impl::ModuleGroupFor(
    size_t modules, int64_t run_id) {
  std::unique_ptr<ModuleGroup>& group = module_groups[modules];
  if (group == nullptr) {
    auto made = std::make_unique<ModuleGroup>();
    made->trials = std::max<size_t>(1, kModuleRowsPerInsert / modules);
    MMRL_ASSIGN_OR_RETURN(made->many, db.Prepare(ModuleGroupSql(modules, made->trials)));
    MMRL_ASSIGN_OR_RETURN(made->one, db.Prepare(ModuleGroupSql(modules, 1)));
    group = std::move(made);
  }
  MMRL_RETURN_IF_ERROR(group->many.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(group->one.Bind(1, run_id));
  return group.get();
}

absl::StatusOr<ResultsStore::Impl::RunStateRow> ResultsStore::Impl::RunState(int64_t run_id) {
  ScopedReset reset(&run_state);
  MMRL_RETURN_IF_ERROR(run_state.Bind(1, run_id));
  MMRL_ASSIGN_OR_RETURN(const bool row, run_state.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("run ", run_id, " does not exist"));
  return RunStateRow{run_state.ColumnText(0), run_state.ColumnInt64(1), run_state.ColumnInt64(2),
                     run_state.ColumnInt64(3)};
}

absl::Status ResultsStore::Impl::InsertProvenance(int64_t run_id, const RunProvenance& p,
                                                  int64_t attempt) {
  if (p.process == nullptr) return absl::OkStatus();  // unknown: no row
  const ProcessProvenance& b = *p.process;
  ScopedReset reset(&insert_provenance);
  Params q(insert_provenance, 1);
  q.Int(run_id);
  for (const std::string* text : {&b.version, &b.git_commit}) q.Text(*text);
  q.Int(b.git_dirty ? 1 : 0);
  for (const std::string* text : {&b.diff_hash, &b.compiler, &b.flags, &b.eigen, &b.tbb,
                                  &b.protobuf, &b.grpc, &b.sqlite, &b.fingerprint, &b.host}) {
    q.Text(*text);
  }
  q.Int(b.pid);
  q.Int(p.threads);
  q.Int(attempt);
  const std::string started = IsoMillis(p.started_unix_ms);
  const std::string finished = IsoMillis(p.finished_unix_ms);
  q.Text(started);
  q.Text(finished);
  q.Double(p.duration_s);
  MMRL_RETURN_IF_ERROR(q.status());
  return insert_provenance.Run();
}

// ---- ResultsStore ----------------------------------------------------------

ResultsStore::ResultsStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ResultsStore::~ResultsStore() = default;

absl::StatusOr<std::unique_ptr<ResultsStore>> ResultsStore::Open(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  MMRL_ASSIGN_OR_RETURN(impl->db, Db::Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE));
  Db& db = impl->db;
  const int rc = sqlite3_busy_timeout(db.get(), kBusyTimeoutMs);
  if (rc != SQLITE_OK) return db.Error(rc, "set busy timeout");
  // Refuse what we must not touch (not SQLite, a newer or a foreign schema)
  // before changing anything, the journal mode included.
  MMRL_ASSIGN_OR_RETURN(const SchemaState state, ReadSchemaState(db));
  MMRL_RETURN_IF_ERROR(CheckSchemaState(state, path));
  MMRL_RETURN_IF_ERROR(ConfigureConnection(db));
  MMRL_RETURN_IF_ERROR(Migrate(db, state));
  MMRL_RETURN_IF_ERROR(impl->PrepareStatements());
  return std::unique_ptr<ResultsStore>(new ResultsStore(std::move(impl)));
}

absl::StatusOr<int64_t> ResultsStore::EnsureSweep(const std::string& name,
                                                  const std::string& spec_json,
                                                  std::span<const PlannedRun> runs) {
  if (name.empty()) return absl::InvalidArgumentError("sweep name must not be empty");
  std::unordered_set<std::string_view> keys;
  for (const PlannedRun& run : runs) {
    if (run.run_key.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("sweep '", name, "': a planned run has an empty run key"));
    }
    if (!keys.insert(run.run_key).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("sweep '", name, "': run key '", run.run_key, "' appears more than once"));
    }
    MMRL_RETURN_IF_ERROR(ValidatePlan(run));
  }

  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  {
    ScopedReset reset(&s.find_sweep);
    MMRL_RETURN_IF_ERROR(s.find_sweep.Bind(1, std::string_view(name)));
    MMRL_ASSIGN_OR_RETURN(const bool found, s.find_sweep.Step());
    if (found) {
      // Resume: nothing is written (the transaction rolls back empty).
      if (s.find_sweep.ColumnText(1) == spec_json) return s.find_sweep.ColumnInt64(0);
      return absl::FailedPreconditionError(
          absl::StrCat("sweep '", name,
                       "' already exists in this database with a different specification; use "
                       "a new name or a new database"));
    }
  }
  MMRL_RETURN_IF_ERROR(s.insert_sweep.Bind(1, std::string_view(name)));
  MMRL_RETURN_IF_ERROR(s.insert_sweep.Bind(2, std::string_view(spec_json)));
  MMRL_RETURN_IF_ERROR(s.insert_sweep.Run());
  const int64_t sweep_id = s.db.LastInsertRowid();
  MMRL_RETURN_IF_ERROR(s.PlanRuns(sweep_id, runs));
  MMRL_RETURN_IF_ERROR(txn.Commit());
  return sweep_id;
}

absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> ResultsStore::FindSweep(
    const std::string& name) {
  Impl& s = *impl_;
  ScopedReset reset(&s.find_sweep);
  MMRL_RETURN_IF_ERROR(s.find_sweep.Bind(1, std::string_view(name)));
  MMRL_ASSIGN_OR_RETURN(const bool found, s.find_sweep.Step());
  if (!found) return std::optional<std::pair<int64_t, std::string>>();
  return std::make_optional(
      std::make_pair(s.find_sweep.ColumnInt64(0), s.find_sweep.ColumnText(1)));
}

absl::Status ResultsStore::GrowSweep(int64_t sweep_id, const std::string& stored_spec,
                                     const std::string& spec_json,
                                     std::span<const PlannedRun> runs) {
  for (const PlannedRun& run : runs) MMRL_RETURN_IF_ERROR(ValidatePlan(run));
  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  {
    ScopedReset reset(&s.grow_sweep);
    MMRL_RETURN_IF_ERROR(s.grow_sweep.Bind(1, sweep_id));
    MMRL_RETURN_IF_ERROR(s.grow_sweep.Bind(2, std::string_view(spec_json)));
    MMRL_RETURN_IF_ERROR(s.grow_sweep.Bind(3, std::string_view(stored_spec)));
    MMRL_RETURN_IF_ERROR(s.grow_sweep.Run());
    if (s.db.Changes() != 1) {
      return absl::FailedPreconditionError(
          absl::StrCat("sweep ", sweep_id, " changed while it was being grown; submit it again"));
    }
  }
  MMRL_RETURN_IF_ERROR(s.PlanRuns(sweep_id, runs));
  return txn.Commit();
}

absl::StatusOr<std::vector<RunRow>> ResultsStore::ListRuns(int64_t sweep_id,
                                                           const std::string& status) {
  if (!status.empty() && !IsRunStatus(status)) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown run status '", status, "' (pending|running|done|failed|cancelled)"));
  }
  Impl& s = *impl_;
  // One read transaction: the sweep check and the listing see the same snapshot.
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin(Transaction::Mode::kDeferred));
  {
    ScopedReset reset(&s.sweep_exists);
    MMRL_RETURN_IF_ERROR(s.sweep_exists.Bind(1, sweep_id));
    MMRL_ASSIGN_OR_RETURN(const bool found, s.sweep_exists.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("sweep ", sweep_id, " does not exist"));
  }
  Stmt& query = status.empty() ? s.list_runs : s.list_runs_with_status;
  ScopedReset reset(&query);
  MMRL_RETURN_IF_ERROR(query.Bind(1, sweep_id));
  if (!status.empty()) MMRL_RETURN_IF_ERROR(query.Bind(2, std::string_view(status)));
  std::vector<RunRow> rows;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, query.Step());
    if (!row) break;
    RunRow& r = rows.emplace_back();
    r.run_id = query.ColumnInt64(0);
    if (!query.ColumnIsNull(1)) r.sweep_id = query.ColumnInt64(1);
    r.plan.run_key = query.ColumnText(2);
    r.plan.experiment = query.ColumnText(3);
    r.plan.agent = query.ColumnText(4);
    r.plan.seed = static_cast<uint64_t>(query.ColumnInt64(5));  // CHECK(seed >= 0)
    r.plan.trials = static_cast<int>(query.ColumnInt64(6));
    r.plan.config_json = query.ColumnText(7);
    r.status = query.ColumnText(8);
    r.error = query.ColumnText(9);
    r.lease_epoch = query.ColumnInt64(10);
    r.attempts = static_cast<int>(query.ColumnInt64(11));
  }
  MMRL_RETURN_IF_ERROR(txn.Commit());
  return rows;
}

absl::StatusOr<int64_t> ResultsStore::InsertCompletedRun(const PlannedRun& plan,
                                                         const RunResult& result) {
  MMRL_RETURN_IF_ERROR(ValidatePlan(plan));
  const std::string what = absl::StrCat("standalone run '", plan.run_key, "'");
  if (ResultTrials(result) != static_cast<size_t>(plan.trials)) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, " requested ", plan.trials, " trials but the result has ", ResultTrials(result)));
  }
  MMRL_RETURN_IF_ERROR(ValidateResult(result, what));

  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  const std::string identity = RunIdentity(plan.config_json);
  MMRL_ASSIGN_OR_RETURN(const auto stored, s.FindIdentity(identity, plan.config_json));
  if (stored) {
    return absl::AlreadyExistsError(
        absl::StrCat(what, ": this configuration and seed is stored already, as run ",
                     stored->run_id, " (", stored->status, "); a run is stored once per database"));
  }
  MMRL_RETURN_IF_ERROR(s.BindPlan(s.insert_done_run, 1, plan));
  MMRL_RETURN_IF_ERROR(s.insert_done_run.Bind(7, std::string_view(identity)));
  MMRL_RETURN_IF_ERROR(s.insert_done_run.Run());
  const int64_t run_id = s.db.LastInsertRowid();  // result.run_id is not used
  MMRL_RETURN_IF_ERROR(s.InsertResults(run_id, result));
  MMRL_RETURN_IF_ERROR(s.InsertProvenance(run_id, result.provenance, 1));
  MMRL_RETURN_IF_ERROR(txn.Commit());
  return run_id;
}

absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> ResultsStore::FindRun(
    const std::string& config_json) {
  MMRL_ASSIGN_OR_RETURN(const auto stored,
                        impl_->FindIdentity(RunIdentity(config_json), config_json));
  if (!stored) return std::optional<std::pair<int64_t, std::string>>();
  return std::make_optional(std::make_pair(stored->run_id, stored->status));
}

absl::Status ResultsStore::CommitRuns(std::span<const RunResult> results) {
  if (results.empty()) return absl::OkStatus();
  std::unordered_set<int64_t> ids;
  for (const RunResult& result : results) {
    if (!ids.insert(result.run_id).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("run ", result.run_id, " appears more than once in one commit"));
    }
    MMRL_RETURN_IF_ERROR(ValidateResult(result, absl::StrCat("run ", result.run_id)));
  }

  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  for (const RunResult& result : results) {
    MMRL_ASSIGN_OR_RETURN(const Impl::RunStateRow state, s.RunState(result.run_id));
    const std::string& status = state.status;
    const int64_t requested = state.trials;
    if (status == "done") {
      return absl::FailedPreconditionError(absl::StrCat(
          "run ", result.run_id, " is already done; its results were committed before"));
    }
    if (static_cast<int64_t>(ResultTrials(result)) != requested) {
      return absl::InvalidArgumentError(absl::StrCat("run ", result.run_id, " requested ",
                                                     requested, " trials but the result has ",
                                                     ResultTrials(result)));
    }
    MMRL_RETURN_IF_ERROR(s.InsertResults(result.run_id, result));
    MMRL_RETURN_IF_ERROR(
        s.InsertProvenance(result.run_id, result.provenance, state.earlier + state.attempts + 1));
    MMRL_RETURN_IF_ERROR(s.mark_done.Bind(1, result.run_id));
    MMRL_RETURN_IF_ERROR(s.mark_done.Run());
  }
  return txn.Commit();
}

absl::Status ResultsStore::FailRun(int64_t run_id, const std::string& error) {
  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  MMRL_ASSIGN_OR_RETURN(const auto state, s.RunState(run_id));
  // A run whose results are committed stays done: a late failure report (say
  // from a worker whose lease had expired) must not relabel it.
  if (state.status == "done") {
    return absl::FailedPreconditionError(
        absl::StrCat("run ", run_id, " is already done; not marking it failed"));
  }
  MMRL_RETURN_IF_ERROR(s.mark_failed.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(s.mark_failed.Bind(2, std::string_view(error)));
  MMRL_RETURN_IF_ERROR(s.mark_failed.Run());
  return txn.Commit();
}

absl::StatusOr<std::optional<ProcessProvenance>> ResultsStore::SweepBinding(int64_t sweep_id) {
  Impl& s = *impl_;
  ScopedReset reset(&s.sweep_binding);
  MMRL_RETURN_IF_ERROR(s.sweep_binding.Bind(1, sweep_id));
  MMRL_ASSIGN_OR_RETURN(const bool row, s.sweep_binding.Step());
  if (!row) return std::optional<ProcessProvenance>();
  ProcessProvenance p;
  p.version = s.sweep_binding.ColumnText(0);
  p.git_commit = s.sweep_binding.ColumnText(1);
  p.git_dirty = s.sweep_binding.ColumnInt64(2) != 0;
  p.diff_hash = s.sweep_binding.ColumnText(3);
  p.fingerprint = s.sweep_binding.ColumnText(4);
  return std::optional<ProcessProvenance>(std::move(p));
}

absl::StatusOr<std::vector<SweepRow>> ResultsStore::ListSweeps() {
  Impl& s = *impl_;
  ScopedReset reset(&s.list_sweeps);
  std::vector<SweepRow> rows;
  for (;;) {
    MMRL_ASSIGN_OR_RETURN(const bool row, s.list_sweeps.Step());
    if (!row) break;
    rows.push_back(
        {s.list_sweeps.ColumnInt64(0), s.list_sweeps.ColumnText(1), s.list_sweeps.ColumnText(2)});
  }
  return rows;
}

absl::Status ResultsStore::RecordLeases(std::span<const LeaseRecord> leases) {
  if (leases.empty()) return absl::OkStatus();
  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  for (const LeaseRecord& lease : leases) {
    MMRL_RETURN_IF_ERROR(s.record_lease.Bind(1, lease.run_id));
    MMRL_RETURN_IF_ERROR(s.record_lease.Bind(2, lease.epoch));
    MMRL_RETURN_IF_ERROR(s.record_lease.Run());
    if (s.db.Changes() != 1) {
      return absl::FailedPreconditionError(
          absl::StrCat("run ", lease.run_id, " is not pending or running; cannot lease it"));
    }
  }
  return txn.Commit();
}

absl::Status ResultsStore::RequeueRun(int64_t run_id, int attempts) {
  Impl& s = *impl_;
  MMRL_RETURN_IF_ERROR(s.requeue_run.Bind(1, run_id));
  MMRL_RETURN_IF_ERROR(s.requeue_run.Bind(2, attempts));
  return s.requeue_run.Run();
}

absl::StatusOr<int64_t> ResultsStore::RequeueInterrupted() {
  Impl& s = *impl_;
  MMRL_RETURN_IF_ERROR(s.requeue_running.Run());
  return s.db.Changes();
}

absl::StatusOr<int64_t> ResultsStore::CancelRuns(int64_t sweep_id) {
  Impl& s = *impl_;
  MMRL_RETURN_IF_ERROR(s.cancel_runs.Bind(1, sweep_id));
  MMRL_RETURN_IF_ERROR(s.cancel_runs.Run());
  return s.db.Changes();
}

absl::StatusOr<std::vector<RunRow>> ResultsStore::RequeueRuns(const std::string& name,
                                                              Requeue which, bool failed_only) {
  const char* command = which == Requeue::kResume ? "resume" : "retry";
  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  MMRL_ASSIGN_OR_RETURN(const auto sweep, FindSweep(name));
  if (!sweep) {
    return absl::NotFoundError(absl::StrCat("no sweep named '", name, "' in this database"));
  }
  MMRL_ASSIGN_OR_RETURN(std::vector<RunRow> rows, ListRuns(sweep->first));
  std::vector<RunRow> taken;
  int64_t done = 0, failed = 0, cancelled = 0;
  for (RunRow& row : rows) {
    done += row.status == "done";
    failed += row.status == "failed";
    cancelled += row.status == "cancelled";
    const bool take = row.status == "cancelled"
                          ? which == Requeue::kResume || !failed_only
                          : row.status == "failed" && which == Requeue::kRetry;
    if (take) taken.push_back(std::move(row));
  }
  if (taken.empty()) {
    const std::string counts =
        absl::StrCat(rows.size(), " runs: ", done, " done, ", failed, " failed, ", cancelled,
                     " cancelled, ", rows.size() - done - failed - cancelled, " queued");
    if (which == Requeue::kResume) {
      return absl::FailedPreconditionError(
          absl::StrCat("sweep '", name, "' is not cancelled (", counts,
                       "): only a cancelled sweep resumes; `mmrl retry` re-queues failed runs"));
    }
    return absl::FailedPreconditionError(
        absl::StrCat("sweep '", name, "' has no ", failed_only ? "failed" : "failed or cancelled",
                     " run to retry (", counts, ")"));
  }
  for (RunRow& row : taken) {
    MMRL_RETURN_IF_ERROR(s.insert_retry.Bind(1, row.run_id));
    MMRL_RETURN_IF_ERROR(s.insert_retry.Bind(2, std::string_view(command)));
    MMRL_RETURN_IF_ERROR(s.insert_retry.Run());
    MMRL_RETURN_IF_ERROR(s.requeue_retried.Bind(1, row.run_id));
    MMRL_RETURN_IF_ERROR(s.requeue_retried.Run());
    row.status = "pending";
    row.attempts = 0;
    row.error.clear();
  }
  MMRL_RETURN_IF_ERROR(txn.Commit());
  return taken;
}

absl::Status ResultsStore::RunBatch(std::span<const Op> ops, std::vector<absl::Status>* results) {
  results->clear();
  Impl& s = *impl_;
  Transaction txn(&s.db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  for (const Op& op : ops) {
    Transaction savepoint(&s.db);
    absl::Status status = savepoint.Begin();
    if (status.ok()) status = op(*this);
    if (status.ok()) status = savepoint.Commit();
    results->push_back(status);  // on failure `savepoint` rolls back to its start
    if (!status.ok() && s.db.InAutocommit()) {
      // SQLite rolled the whole transaction back (it may after FULL, IOERR,
      // NOMEM, BUSY): the ops before this one are gone too, and the ones
      // after would each commit on their own. Fail the batch instead.
      return status;
    }
  }
  return txn.Commit();
}

absl::Status ResultsStore::LimitSize(int64_t max_bytes) {
  if (max_bytes < 0) return absl::InvalidArgumentError("a size limit must be >= 0 bytes");
  Db& db = impl_->db;
  MMRL_ASSIGN_OR_RETURN(const int64_t page_size, db.QueryInt64("PRAGMA page_size"));
  // 4294967294: SQLite's default (and largest) max_page_count.
  constexpr int64_t kSqliteMaxPages = 4294967294;
  const int64_t pages = max_bytes == 0
                            ? kSqliteMaxPages
                            : std::max<int64_t>(1, max_bytes / std::max<int64_t>(page_size, 1));
  return db.QueryInt64(absl::StrCat("PRAGMA max_page_count = ", std::min(pages, kSqliteMaxPages)))
      .status();
}

absl::Status ResultsStore::ProbeWrite() {
  Db& db = impl_->db;
  Transaction txn(&db);
  MMRL_RETURN_IF_ERROR(txn.Begin());
  MMRL_ASSIGN_OR_RETURN(const int64_t version, db.QueryInt64("PRAGMA user_version"));
  MMRL_RETURN_IF_ERROR(db.Exec(absl::StrCat("PRAGMA user_version = ", version)));
  return txn.Commit();
}

void ResultsStore::DelegateCheckpoints(WalCheckpointer* checkpointer) {
  // Called by SQLite after each commit with the WAL's size in pages.
  auto hook = [](void* arg, sqlite3* db, const char* name, int pages) -> int {
    if (pages >= WalCheckpointer::kInlinePages) {
      // As SQLite's default hook: errors (BUSY while the checkpointer runs)
      // are left for the next commit.
      (void)sqlite3_wal_checkpoint_v2(db, name, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    } else if (pages >= WalCheckpointer::kRequestPages) {
      static_cast<WalCheckpointer*>(arg)->Request();
    }
    return SQLITE_OK;
  };
  sqlite3_wal_hook(impl_->db.get(), hook, checkpointer);
}

}  // namespace mmrl::store
