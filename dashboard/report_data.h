// Reads what the report needs from a results database, opened read-only, and
// reduces it to per-run aggregates in one streaming pass over each run's
// trials: the report's size and time then depend on the number of runs, not
// on the number of trials.
//
// The store is read through store::ResultsReader (server/store/results_reader.h),
// which keeps the tolerance of older stores: the columns of schema version 1
// (README.md) are required; what the pendulum adds (schema version 3) is used
// when present and ignored when absent (an older database):
//   trials.upright_time      s with |wrap(th - pi)| < pi/4 in a pendulum trial
//                            (success: >= 10 s); trials.t_up is read instead
//                            when a store has that column and not upright_time
//   module_metrics 'a21'     a module's learned slope a21 per trial (Figure 8);
//                            module_trials.a21 where a store has that column;
//                            'b', its torque gain (Figure 8's floor), when present
//   traces                   per-step traces (Figure 4)
//   snapshots kind 'model'   MLQC module models (Figures 5, 6, 8c-e; the 23-value
//                            layout of core/pendulum/mlqc_snapshot.h): every snapshot trial
//                            of each group's first run, and the latest of every run
// A database of a newer schema version is read as long as these tables and
// columns exist.
//
// Thread safety: LoadReportData is a pure function of the file's contents; it
// reads the runs' trials on two readers of its own in two threads.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "claims/evaluate.h"
#include "core/hunting/specialisation.h"
#include "server/store/results_reader.h"

namespace mmrl::dashboard {

// Trials per epoch in the hunting task's learning curves (Figure 2).
inline constexpr int kHuntingEpoch = 200;
// Other experiments' curves are cut into at most this many bins per run.
inline constexpr int kMaxBinsPerRun = 250;

struct RunInfo {
  int64_t run_id = 0;
  std::string sweep;  // "" for a standalone `mmrl run`
  std::string experiment, agent, run_key;
  int64_t seed = 0;
  int trials = 0;           // requested (= stored, the run is done)
  std::string config_json;  // runs.config
  // key=value segments of the run key other than trials and seed (the swept
  // parameters), in key order.
  std::vector<std::pair<std::string, std::string>> params;
  int group = -1;  // index into ReportData::groups
  // Pendulum runs, from the stored resolved configuration (never re-defaulted
  // here; a configuration that does not resolve leaves these zero): trial
  // length, physics for the true section curve, the non-stationary schedule,
  // and the number of modules (0: not modular).
  double dt = 0, trial_time = 0, g = 0, m = 0, l = 0, m2 = 0, l2 = 0;
  double control_cost = 0;  // R of eq 47
  int switch_trial = 0, modules = 0;
  // MLQC runs: the discount time constant tau of eq 42 (s), whether b is
  // learned, and its floor; whether R_i is learned (else R_i = control_cost).
  double tau = 0, b_floor = 0;
  bool learn_b = false, learn_r = false;
  // MLQC runs: the preset ("b1", "b0", "paper", "b2"; "" otherwise) and
  // whether the modules started from exact local models (exact_init).
  std::string preset;
  bool exact_init = false;
};

// Per-run reduction of the trials table.
struct RunAggregate {
  int bin = 1;                                // trials per bin
  std::vector<double> bin_steps, bin_reward;  // means per bin (reward NaN if all NULL)
  int final_first = 0;                        // first trial of the final window (last fifth)
  double final_steps = 0, final_reward = 0;   // means over the final window
  // Trials to criterion (hunting: last trial of the first epoch whose mean steps
  // <= kHuntingCriterionSteps; with t_up: the first trial that starts 3
  // consecutive successes); +inf if never reached, NaN if not measurable.
  double trials_to_criterion = 0;
  int successes_t_up = -1;  // trials with t_up >= 10 s; -1 without a t_up column
  // Module specialisation over the final window (hunting runs with modules).
  std::optional<hunting::Specialisation> specialisation;
  // Non-hunting runs only, indexed by trial - 1: the stored reward (NaN if
  // NULL), steps and condition of every trial, and each module's a21 (NaN
  // where not stored; empty without an a21 source).
  std::vector<double> trial_reward;
  std::vector<int> trial_steps, trial_condition;
  std::vector<double> trial_upright;     // s upright (NaN where NULL or without the column)
  std::vector<std::vector<double>> a21;  // [module][trial - 1]
  std::vector<std::vector<double>> b;    // [module][trial - 1] learned b (module_metrics 'b')
  // Figure 8 in time (core/pendulum/pendulum_run.h), runs with a switch
  // schedule only, [trial - 1], NaN where not stored; empty without any.
  std::vector<double> handover_delay, false_switches;
};

// Runs that differ only by their seed.
struct Group {
  std::string sweep, experiment, agent;
  std::string label;  // "eta_f=0.1 trials=5000", "default trials=5000"
  std::vector<std::pair<std::string, std::string>> params;  // of the first run key
  // Every distinct parameter set under which this configuration was keyed (a
  // sweep that varies one parameter at a time keys the default configuration
  // once per axis, e.g. eta=0.1 and sigma=1).
  std::vector<std::vector<std::pair<std::string, std::string>>> aliases;
  int trials = 0;
  std::vector<int> runs;  // indices into ReportData::runs, by seed order
  // From the stored resolved configuration (runner/config_diff.h), never from
  // the run key: the env and agent fields that differ from the default of
  // (experiment, agent), and whether there are none. A configuration that
  // does not resolve is not the default.
  std::vector<std::pair<std::string, std::string>> config_diff;
  std::vector<std::pair<std::string, std::string>> env_diff;  // the env part of config_diff
  std::string env_key;  // equal iff two groups face the same environment ("" unresolved)
  bool is_default = false;
};

struct SnapshotArray {
  int module = 0;
  std::string kind;
  std::vector<double> values;  // NaN for a JSON null
};

struct ReportData {
  std::string db_path;
  std::optional<std::string> sweep_filter;
  // Nodes per axis of the grid on which the report solves the pendulum tasks'
  // optimum (dashboard/pendulum_optimum.h); 0: none drawn. Not read from the
  // store: `mmrl report` sets it (--optimum-nodes, default 216).
  int optimum_nodes = 0;
  int64_t schema_version = 0;
  std::vector<std::string> sweeps;       // names of the sweeps read, in id order
  std::vector<RunInfo> runs;             // done runs only
  std::vector<RunAggregate> aggregates;  // parallel to runs
  std::vector<Group> groups;
  // The claims of the sweeps read that state any (claims/evaluate.h), in
  // sweep order: the "Claims of your sweeps" section.
  std::vector<claims::SweepClaims> sweep_claims;
  int64_t runs_not_done = 0;  // pending, running, failed or cancelled: left out
  // Runs left out because their group already holds a run with the same seed:
  // a run is a pure function of (configuration, seed), so such a run is an
  // exact copy and counting it again would be pseudo-replication.
  int64_t duplicate_runs = 0;
  // The builds that ran the done runs (the provenance table, v4), in the
  // order of their first run; runs without provenance as one unknown group.
  std::vector<store::BuildGroup> builds;
  bool has_t_up = false, has_a21 = false;
  std::string upright_column;  // "upright_time", "t_up" or "" (has_t_up: not "")
  std::string a21_source;      // "module_metrics", "module_trials.a21" or ""
  bool has_traces = false;

  // Figure 4: one stored per-step trace (of an MLQC run with 2 modules if
  // there is one, its latest traced trial; else the first trace found).
  struct Trace {
    int run = -1;  // index into runs
    int trial = 0;
    std::vector<std::string> columns;
    std::vector<double> data;  // rows concatenated
  };
  std::optional<Trace> trace;

  // Figure 3: the MMRL run with the latest 'value'/'prediction' snapshot.
  int fig3_run = -1;  // index into runs
  int fig3_trial = 0;
  std::vector<SnapshotArray> fig3;
  // The latest snapshot of one run: Figure 3 across seeds (value and
  // prediction maps), Figures 5 and 6 across seeds (models).
  struct RunSnapshots {
    int run = -1;  // index into runs
    int trial = 0;
    std::vector<SnapshotArray> arrays;
  };
  // Figure 3 across seeds: the latest value/prediction snapshot of every run
  // of fig3_run's group (fig3_run's own included), in seed order.
  std::vector<RunSnapshots> fig3_seeds;

  // Figures 5, 6, 8c-e (non-hunting experiments): every snapshot trial of the
  // first run of each group that has any, in trial order.
  struct GroupSnapshots {
    int group = -1;
    int trial = 0;
    std::vector<SnapshotArray> arrays;
  };
  std::vector<GroupSnapshots> other_snapshots;
  // Figures 5 and 6 over all seeds: the latest snapshot of every MLQC run.
  std::vector<RunSnapshots> latest_models;

  // Figure 8: a21 per module and trial of the first run of each non-hunting
  // group (when module_trials.a21 exists), downsampled like the curves.
  struct A21Series {
    int group = -1;
    int run = -1;
    int bin = 1;
    std::vector<std::vector<double>> per_module;  // [module][bin] mean a21
  };
  std::vector<A21Series> a21;
};

inline constexpr double kHuntingCriterionSteps = 10;  // SPEC 8: "epoch 2 <= 10"

// Reads `db_path` read-only (SQLITE_OPEN_READONLY); with `sweep`, only that
// sweep's runs. NOT_FOUND if the sweep does not exist; FAILED_PRECONDITION if
// the file is not an mmrl-farm results store. The result's optimum_nodes is
// `optimum_nodes`; `runs_read`, if set, is called with the data as soon as
// its runs and groups are read (the rest is not read yet), on this thread.
absl::StatusOr<ReportData> LoadReportData(
    const std::string& db_path, const std::optional<std::string>& sweep, int optimum_nodes = 0,
    const std::function<void(const ReportData&)>& runs_read = nullptr);

// Parses a snapshot's JSON array of numbers (null -> NaN).
absl::StatusOr<std::vector<double>> ParseNumberArray(const std::string& json);
// Parses a JSON array of strings (a trace's column names; escapes other than
// \" and \\ are refused).
absl::StatusOr<std::vector<std::string>> ParseStringArray(const std::string& json);

}  // namespace mmrl::dashboard
