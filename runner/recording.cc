#include "runner/recording.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmrl::runner {

int FinalWindowFirst(int trials) { return trials - std::max(1, trials / 5) + 1; }

absl::Status ValidateRecording(const v1::Recording& recording, const std::string& where) {
  const int mode = recording.module_trials();
  if (!v1::Recording::ModuleRows_IsValid(mode)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ".module_trials: unknown mode ", mode,
                                                   "; the modes are ALL, EVERY and NONE"));
  }
  if (mode == v1::Recording::EVERY && recording.every() < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        where,
        ".every: must be >= 1 with module_trials EVERY (trials between kept module rows), "
        "got ",
        recording.every()));
  }
  if (mode != v1::Recording::EVERY && recording.every() != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".every: only with module_trials EVERY, got ", recording.every(),
                     " with ", v1::Recording::ModuleRows_Name(recording.module_trials())));
  }
  const int trials = recording.trials();
  if (trials != v1::Recording::ALL && trials != v1::Recording::EPOCHS) {
    const std::string name = v1::Recording::ModuleRows_Name(recording.trials());
    return absl::InvalidArgumentError(absl::StrCat(where, ".trials: unknown mode ",
                                                   name.empty() ? absl::StrCat(trials) : name,
                                                   "; the modes are ALL and EPOCHS"));
  }
  if (mode == v1::Recording::EPOCHS) {
    return absl::InvalidArgumentError(absl::StrCat(
        where,
        ".module_trials: EPOCHS is a mode of recording.trials; module_trials takes ALL, "
        "EVERY and NONE"));
  }
  if (trials == v1::Recording::EPOCHS && recording.epoch() < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".epoch: must be >= 1 with trials EPOCHS (trials per epoch), got ",
                     recording.epoch()));
  }
  if (trials != v1::Recording::EPOCHS && recording.epoch() != 0) {
    return absl::InvalidArgumentError(absl::StrCat(where, ".epoch: only with trials EPOCHS, got ",
                                                   recording.epoch(), " with trials ALL"));
  }
  if (trials == v1::Recording::EPOCHS && mode != v1::Recording::NONE) {
    return absl::InvalidArgumentError(absl::StrCat(
        where,
        ".module_trials: must be NONE with trials EPOCHS (a run recorded as epochs keeps no "
        "per-trial row of any table), got ",
        RecordingText(recording)));
  }
  std::set<std::string> seen;
  for (int i = 0; i < recording.module_metrics_size(); ++i) {
    const std::string& name = recording.module_metrics(i);
    const std::string field = absl::StrCat(where, ".module_metrics[", i, "]");
    const bool valid =
        !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
          return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' ||
                 c == '-';
        });
    if (!valid) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": '", name, "' is not a metric name ([A-Za-z0-9_.-], 1 to 64 characters)"));
    }
    if (!seen.insert(name).second) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": '", name, "' is given twice"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckRecordedModuleMetrics(const v1::Recording& recording, const TrialMetrics& trial,
                                        const std::string& where) {
  std::vector<std::string> reported;
  if (!trial.module_scalars.empty()) {
    for (const NamedValue& v : trial.module_scalars.front()) reported.emplace_back(v.name);
  }
  for (int i = 0; i < recording.module_metrics_size(); ++i) {
    const std::string& name = recording.module_metrics(i);
    if (std::find(reported.begin(), reported.end(), name) != reported.end()) continue;
    return absl::InvalidArgumentError(absl::StrCat(
        where, ".module_metrics[", i, "]: the runs report no module metric '", name, "' (",
        reported.empty() ? "they report none" : "they report " + absl::StrJoin(reported, ", "),
        ")"));
  }
  return absl::OkStatus();
}

bool KeepsModuleMetric(const v1::Recording& recording, std::string_view name) {
  if (recording.trials() == v1::Recording::EPOCHS) return false;  // no per-trial rows
  if (recording.module_metrics().empty()) return true;
  for (const std::string& kept : recording.module_metrics()) {
    if (kept == name) return true;
  }
  return false;
}

bool KeepsModuleRows(const v1::Recording& recording, int trial) {
  switch (recording.module_trials()) {
    case v1::Recording::EVERY:
      return recording.every() > 0 && trial % recording.every() == 0;
    case v1::Recording::NONE:
      return false;
    default:
      return true;
  }
}

bool KeepsAllModuleRows(const v1::Recording& recording) {
  return recording.module_trials() == v1::Recording::ALL;
}

std::string RecordingText(const v1::Recording& recording) {
  std::string text = v1::Recording::ModuleRows_Name(recording.module_trials());
  if (text.empty()) text = absl::StrCat(recording.module_trials());
  if (recording.module_trials() == v1::Recording::EVERY)
    absl::StrAppend(&text, " ", recording.every());
  return text;
}

bool KeepsTrialRows(const v1::Recording& recording) {
  return recording.trials() != v1::Recording::EPOCHS;
}

int EpochTrials(const v1::Recording& recording) {
  return recording.trials() == v1::Recording::EPOCHS ? std::max(1, recording.epoch()) : 1;
}

bool OnEpochBoundaries(const v1::Recording& recording, int first, int last, int trials) {
  const int k = EpochTrials(recording);
  return first >= 1 && first <= last && last <= trials && (first - 1) % k == 0 &&
         (last % k == 0 || last == trials);
}

std::vector<TrialEpoch> ReduceToEpochs(std::span<const TrialMetrics> trials, int epoch) {
  std::vector<TrialEpoch> out;
  const int k = std::max(1, epoch);
  const int T = static_cast<int>(trials.size());
  std::vector<TrialEpoch> by_condition;
  for (int first = 1, last = 0; first <= T; first = last + 1) {
    last = first - 1 + std::min(k, T - first + 1);  // no int overflow for any k
    by_condition.clear();
    for (int t = first; t <= last; ++t) {
      const TrialMetrics& m = trials[static_cast<size_t>(t - 1)];
      const size_t c = static_cast<size_t>(std::max(m.condition, 0));
      if (by_condition.size() <= c) by_condition.resize(c + 1);
      TrialEpoch& e = by_condition[c];
      e.condition = m.condition;
      ++e.trials;
      e.steps += m.steps;
      if (!std::isnan(m.reward)) {
        e.reward += m.reward;
        ++e.reward_trials;
      }
      e.terminated += m.terminated ? 1 : 0;
    }
    for (TrialEpoch& e : by_condition) {
      if (e.trials == 0) continue;
      e.first_trial = first;
      e.last_trial = last;
      out.push_back(e);
    }
  }
  return out;
}

void ApplyRecording(const v1::Recording& recording, int num_conditions, RunResult* result) {
  std::vector<TrialMetrics>& trials = result->trials;
  if (trials.empty()) return;
  TrialMetrics& last = trials.back();
  const size_t modules = last.responsibility.size();
  const size_t conditions = static_cast<size_t>(std::max(num_conditions, 1));
  if (modules > 0) {
    // The sums run in trial order, as hunting::MeasureSpecialisation's over
    // the stored rows do: the reduction is bit for bit what the report
    // computed from every row before (tests/runner/recording_test.cc).
    const bool has_likelihood = last.likelihood.size() == modules;
    const int T = static_cast<int>(trials.size());
    const int first = FinalWindowFirst(T);
    std::vector<double> count(conditions, 0.0);
    std::vector<double> resp(modules * conditions, 0.0);
    std::vector<double> lik(has_likelihood ? modules * conditions : 0, 0.0);
    for (int t = first; t <= T; ++t) {
      const TrialMetrics& m = trials[static_cast<size_t>(t - 1)];
      if (m.steps == 0 || m.responsibility.size() != modules) continue;
      if (has_likelihood && m.likelihood.size() != modules) continue;
      if (m.condition < 0 || static_cast<size_t>(m.condition) >= conditions) continue;
      const size_t c = static_cast<size_t>(m.condition);
      count[c] += 1;
      for (size_t i = 0; i < modules; ++i) {
        resp[i * conditions + c] += m.responsibility[i];
        if (has_likelihood) lik[i * conditions + c] += m.likelihood[i];
      }
    }
    for (size_t i = 0; i < modules; ++i) {
      for (size_t c = 0; c < conditions; ++c) {
        if (count[c] == 0) continue;
        resp[i * conditions + c] /= count[c];
        if (has_likelihood) lik[i * conditions + c] /= count[c];
      }
    }
    last.window_first = first;
    last.window_trials = std::move(count);
    last.window_responsibility = std::move(resp);
    last.window_likelihood = std::move(lik);
  }
  if (!recording.module_metrics().empty()) {
    for (TrialMetrics& t : trials) {
      for (std::vector<NamedValue>& module : t.module_scalars) {
        std::erase_if(module,
                      [&](const NamedValue& v) { return !KeepsModuleMetric(recording, v.name); });
      }
    }
  }
  if (!KeepsTrialRows(recording)) {
    // The epochs' sums, then the last trial alone: the carrier of the final
    // window's reduction, with no per-trial row of its own (ValidateRecording:
    // module_trials NONE, no traces).
    result->epochs = ReduceToEpochs(trials, recording.epoch());
    TrialMetrics carrier = std::move(trials.back());
    carrier.responsibility.clear();
    carrier.likelihood.clear();
    carrier.scalars.clear();
    carrier.module_scalars.clear();
    carrier.trace_columns.clear();
    carrier.trace.clear();
    std::vector<TrialMetrics>().swap(trials);
    trials.push_back(std::move(carrier));
    return;
  }
  if (KeepsAllModuleRows(recording)) return;
  for (TrialMetrics& t : trials) {
    if (KeepsModuleRows(recording, t.trial)) continue;
    std::vector<double>().swap(t.responsibility);
    std::vector<double>().swap(t.likelihood);
  }
}

}  // namespace mmrl::runner
