#include "runner/metrics_rules.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "runner/recording.h"
#include "runner/registry.h"

namespace mmrl::runner {
namespace {

absl::Status Bad(const TrialMetrics& t, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("trial ", t.trial, ": ", what));
}

// Values of a module vector: finite and in [0, 1] (a mean responsibility, a
// mean predicted probability or TD-error likelihood).
absl::Status CheckModuleVector(const TrialMetrics& t, const char* field,
                               const std::vector<double>& v, int size) {
  if (static_cast<int>(v.size()) != size) {
    return Bad(t, absl::StrCat(field, " has ", v.size(), " values; this run has ", size,
                               size == 0 ? " (its agent is not modular)" : " modules"));
  }
  for (size_t i = 0; i < v.size(); ++i) {
    if (!(v[i] >= 0 && v[i] <= 1)) {
      return Bad(t, absl::StrCat(field, "[", i, "] = ", v[i], " is outside [0, 1]"));
    }
  }
  return absl::OkStatus();
}

// The final window's reduction: on a modular run's last trial only, over
// trials FinalWindowFirst..last, counts that are integers and add up to at
// most the window's length, means in [0, 1].
absl::Status CheckWindow(const MetricsRules& rules, const TrialMetrics& t) {
  const TrialShape& shape = rules.shape;
  const bool due = t.trial == rules.trials && shape.responsibility_size > 0;
  if (!due) {
    if (t.window_first != 0 || !t.window_trials.empty() || !t.window_responsibility.empty() ||
        !t.window_likelihood.empty()) {
      return Bad(t, absl::StrCat("a module window, but only a modular run's last trial (",
                                 rules.trials, ") carries one"));
    }
    return absl::OkStatus();
  }
  const int first = FinalWindowFirst(rules.trials);
  if (t.window_first != first) {
    return Bad(t, absl::StrCat("module window from trial ", t.window_first,
                               "; the final window starts at ", first));
  }
  const size_t conditions = static_cast<size_t>(std::max(shape.num_conditions, 1));
  if (t.window_trials.size() != conditions) {
    return Bad(t, absl::StrCat("window_trials has ", t.window_trials.size(),
                               " counts; the run has ", conditions, " conditions"));
  }
  double total = 0;
  for (double n : t.window_trials) {
    if (!(n >= 0) || n != std::floor(n)) {
      return Bad(t, absl::StrCat("window_trials holds ", n, ", not a count"));
    }
    total += n;
  }
  if (total > rules.trials - first + 1) {
    return Bad(t, absl::StrCat("window_trials counts ", total, " trials; the window has ",
                               rules.trials - first + 1));
  }
  const int cells = shape.responsibility_size * static_cast<int>(conditions);
  if (absl::Status s =
          CheckModuleVector(t, "window_responsibility", t.window_responsibility, cells);
      !s.ok()) {
    return s;
  }
  return CheckModuleVector(t, "window_likelihood", t.window_likelihood,
                           shape.likelihood_size > 0 ? cells : 0);
}

}  // namespace

absl::StatusOr<MetricsRules> MetricsRulesOf(const v1::RunSpec& spec) {
  absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(spec);
  if (!run.ok()) return run.status();
  MetricsRules rules;
  rules.trials = spec.trials();
  rules.num_modules = (*run)->num_modules();
  rules.shape = (*run)->trial_shape();
  rules.snapshot_kinds = (*run)->snapshot_kinds();
  rules.snapshot_trials.insert(spec.snapshot_trials().begin(), spec.snapshot_trials().end());
  rules.snapshot_trials.insert(spec.trials());
  rules.trace_trials.insert(spec.trace_trials().begin(), spec.trace_trials().end());
  rules.recording = spec.recording();
  return rules;
}

absl::Status CheckEpochs(const MetricsRules& rules, std::span<const TrialEpoch> epochs) {
  if (KeepsTrialRows(rules.recording)) {
    return absl::InvalidArgumentError("the run keeps its trials rows: it reports no epochs");
  }
  const TrialShape& shape = rules.shape;
  const int k = EpochTrials(rules.recording);
  int first = 1;  // of the epoch due
  size_t i = 0;
  while (i < epochs.size()) {
    // first - 1 + min(k, ...): no int overflow for any k (first + k could).
    const int last = first - 1 + std::min(k, rules.trials - first + 1);
    int64_t count = 0;
    int condition = -1;
    for (; i < epochs.size() && epochs[i].first_trial == first; ++i) {
      const TrialEpoch& e = epochs[i];
      const std::string where = absl::StrCat("epoch ", e.first_trial, "..", e.last_trial,
                                             " condition ", e.condition, ": ");
      if (e.last_trial != last) {
        return absl::InvalidArgumentError(absl::StrCat(where, "ends at ", e.last_trial, ", not ",
                                                       last, " (epochs of ", k, " trials over ",
                                                       rules.trials, ")"));
      }
      if (e.condition <= condition || e.condition >= shape.num_conditions) {
        return absl::InvalidArgumentError(absl::StrCat(
            where, "conditions must ascend, once each, in [0, ", shape.num_conditions, ")"));
      }
      condition = e.condition;
      if (e.trials < 1 || e.trials > last - first + 1) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, e.trials, " trials outside [1, ", last - first + 1, "]"));
      }
      if (e.steps < e.trials * shape.min_steps || e.steps > e.trials * shape.max_steps) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, "steps ", e.steps, " outside the trials' range [",
                         e.trials * shape.min_steps, ", ", e.trials * shape.max_steps, "]"));
      }
      if (e.terminated < 0 || e.terminated > (shape.can_terminate ? e.trials : 0)) {
        return absl::InvalidArgumentError(absl::StrCat(where, "terminated ", e.terminated,
                                                       " outside [0, ",
                                                       shape.can_terminate ? e.trials : 0, "]"));
      }
      // Every trial's reward is finite (CheckTrial), so every one is summed.
      if (e.reward_trials != e.trials || !std::isfinite(e.reward)) {
        return absl::InvalidArgumentError(absl::StrCat(where, "reward ", e.reward, " over ",
                                                       e.reward_trials, " of ", e.trials,
                                                       " trials; every trial's is finite"));
      }
      count += e.trials;
    }
    if (count != last - first + 1) {
      return absl::InvalidArgumentError(absl::StrCat("epoch ", first, "..", last, " counts ", count,
                                                     " trials over its conditions, not ",
                                                     last - first + 1));
    }
    first = last + 1;
  }
  if (first != rules.trials + 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("the epochs cover trials 1..", first - 1, " of the run's ", rules.trials));
  }
  return absl::OkStatus();
}

absl::Status CheckTrial(const MetricsRules& rules, const TrialMetrics& t) {
  const TrialShape& shape = rules.shape;
  if (t.trial < 1 || t.trial > rules.trials) {
    return Bad(t, absl::StrCat("trial number outside 1..", rules.trials));
  }
  if (t.steps < shape.min_steps || t.steps > shape.max_steps) {
    return Bad(t, absl::StrCat("steps ", t.steps, " outside [", shape.min_steps, ", ",
                               shape.max_steps, "]"));
  }
  if (t.terminated && !shape.can_terminate) {
    return Bad(t, "terminated is true, but this run's trials never end in a terminal state");
  }
  if (t.condition < 0 || t.condition >= shape.num_conditions) {
    return Bad(t,
               absl::StrCat("condition ", t.condition, " outside [0, ", shape.num_conditions, ")"));
  }
  if (!std::isfinite(t.reward)) return Bad(t, absl::StrCat("reward ", t.reward, " is not finite"));
  if (KeepsModuleRows(rules.recording, t.trial)) {
    if (absl::Status s =
            CheckModuleVector(t, "responsibility", t.responsibility, shape.responsibility_size);
        !s.ok()) {
      return s;
    }
    if (absl::Status s = CheckModuleVector(t, "likelihood", t.likelihood, shape.likelihood_size);
        !s.ok()) {
      return s;
    }
  } else if (!t.responsibility.empty() || !t.likelihood.empty()) {
    return Bad(t, absl::StrCat("module rows, but the run's recording (module_trials ",
                               RecordingText(rules.recording), ") keeps none of this trial"));
  }
  if (absl::Status s = CheckWindow(rules, t); !s.ok()) return s;
  if (!t.module_scalars.empty() && static_cast<int>(t.module_scalars.size()) != rules.num_modules) {
    return Bad(t, absl::StrCat("module scalars for ", t.module_scalars.size(),
                               " modules; this run has ", rules.num_modules));
  }
  for (const std::vector<NamedValue>& module : t.module_scalars) {
    for (const NamedValue& v : module) {
      if (!KeepsModuleMetric(rules.recording, v.name)) {
        return Bad(t, absl::StrCat("module metric '", v.name,
                                   "', which the run's recording does not keep (module_metrics ",
                                   absl::StrJoin(rules.recording.module_metrics(), ", "), ")"));
      }
    }
  }
  if (!t.trace_columns.empty() || !t.trace.empty()) {
    if (rules.trace_trials.count(t.trial) == 0) {
      return Bad(t, "a trace, but the run traces no such trial (its spec's trace_trials)");
    }
    bool same = t.trace_columns.size() == shape.trace_columns.size();
    for (size_t i = 0; same && i < t.trace_columns.size(); ++i) {
      same = std::strcmp(t.trace_columns[i], shape.trace_columns[i]) == 0;
    }
    if (!same) return Bad(t, "trace columns differ from the run's");
    const size_t want = static_cast<size_t>(t.steps) * shape.trace_columns.size();
    if (t.trace.size() != want) {
      return Bad(t, absl::StrCat("trace of ", t.trace.size(), " values; ", t.steps, " steps x ",
                                 shape.trace_columns.size(), " columns are ", want));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckSnapshot(const MetricsRules& rules, const ModuleSnapshot& s) {
  auto bad = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("snapshot (trial ", s.trial, ", module ",
                                                   s.module, ", kind '", s.kind, "'): ", what));
  };
  if (rules.snapshot_trials.count(s.trial) == 0) {
    return bad("not a snapshot trial of the run (its spec's snapshot_trials, or the last)");
  }
  if (s.module < 0 || s.module >= std::max(rules.num_modules, 1)) {
    return bad(absl::StrCat("the run has ", rules.num_modules, " modules"));
  }
  for (const SnapshotKind& k : rules.snapshot_kinds) {
    if (s.kind != k.kind) continue;
    if (static_cast<int>(s.values.size()) != k.length) {
      return bad(absl::StrCat(s.values.size(), " values; the kind has ", k.length));
    }
    return absl::OkStatus();
  }
  return bad("the agent declares no such kind");
}

}  // namespace mmrl::runner
