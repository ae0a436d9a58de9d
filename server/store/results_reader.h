// Typed reads of a results store, opened read-only: what the report
// (dashboard/report_data.cc), the CLI's summaries and the benches read, so
// that no SQL over the store's tables lives outside server/store/ (`mmrl
// query` passes its user's SQL through and is the one exception).
//
// Older stores: what version 1 declared (tables.h) is required, and Open
// refuses a file without it (FAILED_PRECONDITION, naming the table and the
// column); what later versions or older builds added is read when present
// and reported in layout():
//   upright seconds  trials.upright_time (v3), or trials.t_up where a store
//                    has that column and not upright_time
//   a21 and b        module_metrics 'a21' / 'b' (v3), or module_trials.a21
//                    where a store has that column (a21 only)
//   traces           the traces table (v3)
//   provenance       the provenance table (v4); without it every run's
//                    provenance is unknown (BuildSummary)
//   trial epochs     the trial_epochs table (v9): the trials of a run
//                    recorded as epochs, summed per epoch and condition
//                    (such a run has no trials rows)
//   module windows   the module_windows table (v8): a run's module rows
//                    reduced over its final window; without it (or for a
//                    run of an older build) readers reduce module_trials
// A database of a newer schema version is read as long as these exist.
//
// Thread safety: thread-compatible. A reader is one SQLite connection; use it
// from one thread at a time (open one per thread: readers never block the
// writer, nor each other, in WAL mode).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/store/tables.h"

namespace mmrl::store {

// Which optional columns and tables a store has.
struct StoreLayout {
  int64_t schema_version = 0;  // PRAGMA user_version
  std::string upright_column;  // "upright_time", "t_up" or "" (none)
  // Whether the store has each named scalar column of trials (by TrialScalar;
  // upright_time also when it is t_up).
  std::array<bool, kTrialScalarCount> has_trial_scalar{};
  std::string a21_source;  // "module_metrics", "module_trials.a21" or "" (none)
  bool has_traces = false;
  bool has_trial_metrics = false;   // table trial_metrics (schema 3+)
  bool has_provenance = false;      // the provenance table (v4)
  bool has_sweep_runs = false;      // sweep_runs (v7); before it a run had one sweep
  bool has_module_windows = false;  // the module_windows table (v8)
  bool has_trial_epochs = false;    // the trial_epochs table (v9)
};

// The done runs that share one build (every column of the provenance table
// but the process's and the run's own), for the report's header.
struct BuildGroup {
  bool known = false;  // false: runs with no provenance row (older stores or builds)
  std::string version, git_commit;
  bool git_dirty = false;
  std::string diff_hash, compiler, flags, eigen, tbb, protobuf, grpc, sqlite, fingerprint;
  int64_t runs = 0;
  int64_t hosts = 0;  // distinct hosts that ran them
};

// A run whose status is 'done'.
struct DoneRunRow {
  int64_t run_id = 0;
  std::string sweep;  // "" for a standalone `mmrl run`
  std::string run_key, experiment, agent;
  int64_t seed = 0;
  int trials = 0;           // requested (= stored: the run is done)
  std::string config_json;  // runs.config, the resolved RunSpec
  // runs.config without its seed and snapshot trials (what runs that differ
  // only by seed share), or runs.config itself when it is not valid JSON.
  std::string config_without_seed;
};

// One row of the run_summary view (tables.h Views(), README.md "Views"): a
// run of any status, with its statistics when it is done.
struct RunSummaryRow {
  int64_t run_id = 0;
  std::string sweep;  // "" for a standalone `mmrl run`
  std::string run_key, experiment, agent;
  int64_t seed = 0;
  int trials = 0;  // requested
  std::string status;
  std::string config_flat;      // the view's `config`: the env and agent fields, enums lower case
  std::string config_json;      // runs.config, the resolved RunSpec
  std::string final_metric;     // "steps" or "reward"
  std::optional<double> final;  // mean of the last fifth of the trials
  std::optional<double> trials_to_criterion;  // empty: never (or not done)
  std::optional<bool> success;
};

// Which runs ForEachRunSummary reads (every field optional: all runs).
struct RunFilter {
  std::optional<std::string> sweep;
  std::optional<int64_t> run_id;
  std::optional<std::string> run_key;
};

class Stmt;  // server/store/sqlite.h

// One row of trials, read from the reader's statement when asked for (a
// report that needs only steps reads only steps): valid only inside the
// ForEachTrial callback that hands it out. A NULL value is empty.
class TrialRow {
 public:
  int trial() const;
  int steps() const;
  std::optional<double> reward() const;
  int condition() const;
  bool terminated() const;
  // The named scalar columns (tables.h kTrialScalarColumns) by
  // TrialScalar(name); empty where NULL or where the store has no such column.
  std::optional<double> scalar(size_t index) const;
  // Seconds upright (pendulum), from layout().upright_column.
  std::optional<double> upright() const { return scalar(TrialScalar("upright_time")); }

 private:
  friend class ResultsReader;
  explicit TrialRow(const Stmt* stmt) : stmt_(stmt) {}
  const Stmt* stmt_;
};

// One row of module_trials (the columns the report reads).
struct ModuleTrialRow {
  int trial = 0;
  int module = 0;
  std::optional<double> likelihood;
};

// One row of module_windows (v8): module `module`'s means over the trials of
// `condition` in first_trial..last_trial (steps > 0), `trials` of them.
struct ModuleWindowRow {
  int first_trial = 0, last_trial = 0;
  int module = 0, condition = 0;
  int64_t trials = 0;
  std::optional<double> responsibility, likelihood;  // empty where NULL
};

// One row of trial_epochs (v9): the trials of `condition` in
// first_trial..last_trial of a run recorded as epochs, `trials` of them, and
// their sums.
struct TrialEpochRow {
  int first_trial = 0, last_trial = 0;
  int condition = 0;
  int64_t trials = 0;
  int64_t steps = 0;
  std::optional<double> reward;  // the sum of the non-NaN rewards; empty where NULL
  int64_t reward_trials = 0;     // how many those are
  int64_t terminated = 0;
};

// A module's learned a21 or b in one trial (module_metrics, or
// module_trials.a21 in older stores).
struct ModuleMetricRow {
  int trial = 0;
  int module = 0;
  std::string_view name;  // "a21" or "b"
  std::optional<double> value;
};

struct SnapshotRow {
  int module = 0;
  std::string kind;
  std::string data;  // JSON array of numbers
};

struct TraceRow {
  std::string columns;  // JSON array of names
  std::string data;     // JSON array of numbers, the rows concatenated
};

// A done run's mean over its final window, the last fifth of its trials:
// of the steps for hunting runs, of the (non-NULL) rewards for the others.
struct FinalWindowMean {
  std::string run_key;
  double mean = 0;
};

class ResultsReader {
 public:
  // Opens `path` read-only (Db::OpenForReading: never creates or migrates; a
  // WAL store on read-only media opens immutable). FAILED_PRECONDITION if it
  // is not a readable SQLite database (or, on read-only media, has changes
  // only in its -wal: the message says how to read it) or lacks a column of
  // schema version 1.
  static absl::StatusOr<std::unique_ptr<ResultsReader>> Open(const std::string& path);

  ~ResultsReader();
  ResultsReader(const ResultsReader&) = delete;
  ResultsReader& operator=(const ResultsReader&) = delete;

  const StoreLayout& layout() const;

  // Reads between BeginRead() and EndRead() see one snapshot of the file.
  absl::Status BeginRead();
  absl::Status EndRead();

  // ---- Sweeps and runs ----
  absl::StatusOr<bool> HasSweep(const std::string& name);
  // The sweep's stored specification (sweeps.spec, its canonical JSON);
  // empty if there is no such sweep.
  absl::StatusOr<std::optional<std::string>> SweepSpec(const std::string& name);
  // The sweeps' names in sweep_id order; with `only`, just that sweep's.
  absl::StatusOr<std::vector<std::string>> SweepNames(const std::optional<std::string>& only);
  // Runs not done (pending, running, failed, cancelled), of `sweep` if given.
  absl::StatusOr<int64_t> CountRunsNotDone(const std::optional<std::string>& sweep);
  // The runs of `sweep` as (run key, status), in run_id order.
  // The status of the stored run of this resolved configuration (seed
  // included), nullopt if none: by runs.identity (v7), else by its config.
  absl::StatusOr<std::optional<std::string>> StoredRunStatus(const std::string& config_json);
  absl::StatusOr<std::vector<std::pair<std::string, std::string>>> SweepRuns(
      const std::string& sweep);
  // The done runs in run_id order, of `sweep` if given.
  absl::StatusOr<std::vector<DoneRunRow>> DoneRuns(const std::optional<std::string>& sweep);

  // ---- A run's rows, in key order ----
  // Every trial of a run, in trial order.
  absl::Status ForEachTrial(int64_t run_id, absl::FunctionRef<void(const TrialRow&)> f);
  // The module rows of trials >= first_trial, in (trial, module) order.
  absl::Status ForEachModuleTrial(int64_t run_id, int first_trial,
                                  absl::FunctionRef<void(const ModuleTrialRow&)> f);
  // The module_windows rows of a run in (last_trial, module, condition)
  // order; none in a store without the table (layout().has_module_windows).
  absl::StatusOr<std::vector<ModuleWindowRow>> ModuleWindows(int64_t run_id);
  // The trial_epochs rows of a run in (last_trial, condition) order; none
  // for a run that kept its trials rows, or in a store without the table
  // (layout().has_trial_epochs).
  absl::StatusOr<std::vector<TrialEpochRow>> TrialEpochs(int64_t run_id);
  // a21 and b per (trial, module) in (trial, module) order, from
  // layout().a21_source (nothing without one).
  absl::Status ForEachA21AndB(int64_t run_id, absl::FunctionRef<void(const ModuleMetricRow&)> f);
  // One per-module value per (trial, module), in that order: `metric`
  // "responsibility" or "likelihood" (module_trials), or a module_metrics name
  // ("a21", "b", ...; nothing in a store without module_metrics).
  absl::Status ForEachModuleValue(
      int64_t run_id, const std::string& metric,
      absl::FunctionRef<void(int trial, int module, std::optional<double> value)> f);
  // The named per-trial scalars (trial_metrics) of the given names, in
  // (trial, name) order; nothing without a trial_metrics table.
  struct TrialMetricRow {
    int trial = 0;
    std::string_view name;  // valid during the call
    double value = 0;       // NULL values are skipped
  };
  absl::Status ForEachTrialMetric(int64_t run_id, const std::vector<std::string>& names,
                                  absl::FunctionRef<void(const TrialMetricRow&)> f);
  // The names in trial_metrics of the runs of `sweep` (of every run if not
  // given), ascending; none without a trial_metrics table.
  absl::StatusOr<std::vector<std::string>> TrialMetricNames(
      const std::optional<std::string>& sweep);
  // The latest trial with a snapshot of `kind`; empty if none.
  absl::StatusOr<std::optional<int>> LatestSnapshotTrial(int64_t run_id, const std::string& kind);
  // The trials with any snapshot, ascending.
  absl::StatusOr<std::vector<int>> SnapshotTrials(int64_t run_id);
  // The snapshots of (run, trial) in (kind, module) order.
  absl::StatusOr<std::vector<SnapshotRow>> Snapshots(int64_t run_id, int trial);
  // The latest traced trial; empty if none (or no traces table).
  absl::StatusOr<std::optional<int>> LatestTraceTrial(int64_t run_id);
  absl::StatusOr<std::optional<TraceRow>> Trace(int64_t run_id, int trial);

  // ---- Summaries ----
  // FinalWindowMean of every done run of `sweep`, in run key order.
  absl::StatusOr<std::vector<FinalWindowMean>> FinalWindowMeans(const std::string& sweep);
  // The run_summary rows of the runs `filter` selects, in run_id order (the
  // view's SELECT run inline: a store older than the view answers too).
  absl::Status ForEachRunSummary(const RunFilter& filter,
                                 absl::FunctionRef<void(const RunSummaryRow&)> f);
  // A run's provenance row as (column, value text) in the table's column
  // order without run_id ("" for NULL); empty when the run has none (or the
  // store has no provenance table).
  absl::StatusOr<std::optional<std::vector<std::pair<std::string, std::string>>>> RunProvenance(
      int64_t run_id);
  // The builds that ran the done runs (of `sweep` if given), in the order of
  // their first run; the runs without provenance as one group with known =
  // false (every run when the store has no provenance table).
  absl::StatusOr<std::vector<BuildGroup>> BuildSummary(const std::optional<std::string>& sweep);
  // A bare scan of the whole trials table (the benches' baseline): how many
  // rows and the sum of their steps.
  struct TrialScan {
    int64_t rows = 0;
    int64_t steps = 0;
  };
  absl::StatusOr<TrialScan> ScanTrials();

 private:
  struct Impl;
  explicit ResultsReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmrl::store
