#include "runner/recording.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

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
  return absl::OkStatus();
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
  if (KeepsAllModuleRows(recording)) return;
  for (TrialMetrics& t : trials) {
    if (KeepsModuleRows(recording, t.trial)) continue;
    std::vector<double>().swap(t.responsibility);
    std::vector<double>().swap(t.likelihood);
  }
}

}  // namespace mmrl::runner
