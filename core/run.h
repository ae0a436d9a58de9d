// The one interface through which a run is driven: by `mmrl run`, by the
// in-process sweep runner and by the farm's workers, none of which knows the
// environment or the algorithm behind it.
//
// A run is a pure function of (configuration, seed): the same configuration
// and seed give bit-identical TrialMetrics on any thread, worker or retry. A
// Run object owns all mutable state of one run; it is not thread-safe, but
// different runs share nothing and may run concurrently.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace mmrl {

// A named scalar. `name` points to a string with static storage duration (a
// literal), so that filling metrics per trial allocates nothing.
struct NamedValue {
  const char* name;
  double value;
};

// What one trial produced.
struct TrialMetrics {
  int trial = 0;            // 1-based trial number
  int steps = 0;            // actions taken (hunting: hunter actions, 0..max_steps)
  double reward = 0;        // hunting: sum of rewards over the trial
  bool terminated = false;  // ended in a terminal state (hunting: prey caught)
  int condition = 0;        // hidden task condition (hunting: prey kind, 0..3 = NE,NW,SE,SW)
  // Per module: the mean posterior responsibility over the trial's steps (the
  // prior 1/n for a trial of 0 steps). Empty for a non-modular agent.
  std::vector<double> responsibility;
  // Per module: the mean over the trial's steps of how well the module
  // predicted what happened, evaluated before it learned from it. MMRL: the
  // predicted probability of the observed next state, F_i(s'|s,u) (eq 21);
  // CQ-L: the TD-error likelihood exp(-e_i^2 / 2 sigma^2) (eq 53). 0 for a
  // trial of 0 steps; empty for a non-modular agent. A module has specialised
  // in a prey kind when its mean likelihood on that kind's trials is high.
  std::vector<double> likelihood;
  // Further per-trial scalars of the experiment, in a fixed order per run
  // (pendulum: "upright_time" in s, "sigma", "riccati_fail_fraction", ...).
  std::vector<NamedValue> scalars;
  // Further per-module scalars: module_scalars[i] for module i, in a fixed
  // order per run (pendulum MLQC: "a21", "b", ...). Empty if there are none.
  std::vector<std::vector<NamedValue>> module_scalars;
  // A per-step trace, only for the trials a run was asked to trace (else
  // empty): trace_columns names the columns, trace holds the rows
  // concatenated (steps x columns).
  std::vector<const char*> trace_columns;
  std::vector<double> trace;
  // The reduction of the module rows over a window of trials that ends with
  // this one, filled after the trial loop (runner/recording.h), never by a
  // Run: window_first is the window's first trial (0: no window ends here);
  // over the window's trials of condition c with steps > 0 and module rows,
  // window_trials[c] counts them and window_responsibility[i * C + c] and
  // window_likelihood[i * C + c] are module i's mean responsibility and
  // likelihood (0 where none), C = window_trials.size(). Empty otherwise
  // (likelihood also for an agent that reports none).
  int window_first = 0;
  std::vector<double> window_trials;
  std::vector<double> window_responsibility;
  std::vector<double> window_likelihood;
};

// The value of the scalar `name` in `values`, or `fallback` if absent.
inline double FindValue(const std::vector<NamedValue>& values, std::string_view name,
                        double fallback = 0) {
  for (const NamedValue& v : values) {
    if (name == v.name) return v.value;
  }
  return fallback;
}

// A learned quantity of one module after a given trial (Figure 3 and friends).
struct ModuleSnapshot {
  int trial = 0;     // snapshot taken after this trial (1-based)
  int module = 0;    // 0-based module index
  std::string kind;  // what `values` holds, e.g. "value", "prediction"
  std::vector<double> values;
};

// A kind of snapshot an agent declares (core/agent.h): every ModuleSnapshot
// it emits has one of its declared kinds and that kind's length.
struct SnapshotKind {
  const char* kind;    // ModuleSnapshot::kind, e.g. "value"
  int length;          // ModuleSnapshot::values.size()
  const char* layout;  // what values[k] holds (and the figure it is for)
};

// What every trial of a run reports, as the run declares it (the agent
// conformance suite checks each trial against it): what a receiver that did
// not compute the trials (the farm's coordinator) accepts from a worker.
struct TrialShape {
  int min_steps = 0;  // TrialMetrics::steps is in [min_steps, max_steps]
  int max_steps = 0;
  bool can_terminate = true;  // false: terminated is always false
  int num_conditions = 1;     // condition is in [0, num_conditions)
  // The sizes of responsibility and likelihood of every trial (0 or the
  // run's num_modules()); module_scalars holds 0 or num_modules() rows.
  int responsibility_size = 0;
  int likelihood_size = 0;
  // The columns of a traced trial (empty: the run never traces); a trace
  // holds `steps` rows.
  std::vector<const char*> trace_columns;
};

class Run {
 public:
  virtual ~Run() = default;

  // Runs the next trial and writes its metrics into *out (reusing its storage).
  virtual void RunTrial(TrialMetrics* out) = 0;
  // Number of trials run so far.
  virtual int trials_done() const = 0;
  // Number of modules of the agent (0 if non-modular).
  virtual int num_modules() const = 0;
  // Appends the snapshots of the current state (after trials_done()) to *out:
  // for each module (module 0 alone if non-modular), one of each kind that
  // snapshot_kinds() declares, in that order.
  virtual void Snapshot(std::vector<ModuleSnapshot>* out) const = 0;
  // The kinds Snapshot() emits, declared by the agent.
  virtual std::vector<SnapshotKind> snapshot_kinds() const = 0;
  // What each of its trials reports (see TrialShape).
  virtual TrialShape trial_shape() const = 0;
};

}  // namespace mmrl
