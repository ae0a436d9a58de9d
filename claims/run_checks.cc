#include "claims/run_checks.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <span>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "base/status_macros.h"
#include "checks/mlqc_model.h"
#include "checks/spec8.h"
#include "claims/evaluate.h"
#include "core/hunting/specialisation.h"
#include "core/run.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "runner/config.h"

namespace mmrl::claims {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Input {
  store::ResultsReader& reader;
  const store::DoneRunRow& row;
  const v1::RunSpec& spec;  // resolved
  const RunTrials& trials;
};
using CheckFn = std::function<absl::StatusOr<double>(const Input&)>;

double Bit(bool b) { return b ? 1.0 : 0.0; }

// A snapshot's JSON array of numbers (null: NaN).
absl::StatusOr<std::vector<double>> Numbers(const std::string& json) {
  google::protobuf::ListValue list;
  if (!google::protobuf::util::JsonStringToMessage(json, &list).ok()) {
    return absl::DataLossError("a snapshot is not a JSON array of numbers");
  }
  std::vector<double> out;
  out.reserve(list.values_size());
  for (const google::protobuf::Value& v : list.values()) {
    out.push_back(v.kind_case() == google::protobuf::Value::kNumberValue ? v.number_value() : kNaN);
  }
  return out;
}

// The arrays of kind `kind` (by module) of the latest trial with a snapshot
// of `anchor`; empty if none.
absl::StatusOr<std::map<std::string, std::map<int, std::vector<double>>>> LatestSnapshots(
    const Input& in, const std::string& anchor) {
  std::map<std::string, std::map<int, std::vector<double>>> out;
  MMRL_ASSIGN_OR_RETURN(std::optional<int> trial,
                        in.reader.LatestSnapshotTrial(in.row.run_id, anchor));
  if (!trial) return out;
  MMRL_ASSIGN_OR_RETURN(std::vector<store::SnapshotRow> rows,
                        in.reader.Snapshots(in.row.run_id, *trial));
  for (const store::SnapshotRow& r : rows) {
    MMRL_ASSIGN_OR_RETURN(out[r.kind][r.module], Numbers(r.data));
  }
  return out;
}

// Section 4.1's specialisation over the final fifth, as the report measures
// it (dashboard/report_data.cc MeasureModules); nullopt for a non-modular run.
absl::StatusOr<std::optional<hunting::Specialisation>> Specialisation(const Input& in) {
  const int T = in.trials.count();
  if (T == 0) return std::optional<hunting::Specialisation>();
  const int first = T - std::max(1, T / 5) + 1;
  // The run's stored reduction of that window when it has one (every run of
  // this build: runner/recording.h), else its module rows.
  MMRL_ASSIGN_OR_RETURN(const std::vector<store::ModuleWindowRow> rows,
                        in.reader.ModuleWindows(in.row.run_id));
  if (std::optional<hunting::Specialisation> s = SpecialisationFromWindows(rows, first, T)) {
    if (s->modules == 0) return std::optional<hunting::Specialisation>();
    return s;
  }
  if (!in.trials.epochs.empty()) return std::optional<hunting::Specialisation>();  // no trials
  std::vector<TrialMetrics> window(static_cast<size_t>(T));
  for (int t = first; t <= T; ++t) {
    TrialMetrics& m = window[t - 1];
    m.steps = std::isnan(in.trials.steps[t - 1]) ? 0 : static_cast<int>(in.trials.steps[t - 1]);
    m.condition = in.trials.condition.empty() ? -1 : in.trials.condition[t - 1];
  }
  bool any = false;
  MMRL_RETURN_IF_ERROR(
      in.reader.ForEachModuleTrial(in.row.run_id, first, [&](const store::ModuleTrialRow& r) {
        if (r.trial < first || r.trial > T || r.module < 0 || r.module > 1024) return;
        std::vector<double>& lik = window[r.trial - 1].likelihood;
        if (static_cast<int>(lik.size()) <= r.module) lik.resize(r.module + 1, 0.0);
        lik[r.module] = r.likelihood.value_or(0.0);
        any = true;
      }));
  if (!any) return std::optional<hunting::Specialisation>();
  hunting::Specialisation s = hunting::MeasureSpecialisation(window, first, T);
  if (s.modules == 0) return std::optional<hunting::Specialisation>();
  return std::optional<hunting::Specialisation>(std::move(s));
}

}  // namespace

std::optional<hunting::Specialisation> SpecialisationFromWindows(
    const std::vector<store::ModuleWindowRow>& rows, int first, int last) {
  std::vector<std::array<double, hunting::kNumPreyKinds>> likelihood;
  bool any = false;
  for (const store::ModuleWindowRow& r : rows) {
    if (r.first_trial != first || r.last_trial != last) continue;
    if (r.module < 0 || r.module > 1024 || r.condition < 0 ||
        r.condition >= hunting::kNumPreyKinds) {
      continue;
    }
    if (r.trials > 0 && !r.likelihood.has_value()) return std::nullopt;  // no likelihood
    if (static_cast<int>(likelihood.size()) <= r.module) likelihood.resize(r.module + 1);
    likelihood[r.module][r.condition] = r.trials > 0 ? *r.likelihood : 0.0;
    any = true;
  }
  if (!any) return std::nullopt;
  return hunting::SpecialisationOf(std::move(likelihood));
}

namespace {

// SPEC 8, Fig. 3: the share of modules whose map passes (`all`: 1 if every
// module does, else 0), each module's kind from its specialisation.
absl::StatusOr<double> Figure3(const Input& in, bool prediction, bool all) {
  MMRL_ASSIGN_OR_RETURN(std::optional<hunting::Specialisation> s, Specialisation(in));
  if (!s) return kNaN;
  MMRL_ASSIGN_OR_RETURN(auto snaps, LatestSnapshots(in, prediction ? "prediction" : "value"));
  const auto& maps = snaps[prediction ? "prediction" : "value"];
  if (static_cast<int>(maps.size()) != s->modules) return kNaN;
  int ok = 0;
  for (int i = 0; i < s->modules; ++i) {
    auto it = maps.find(i);
    if (it == maps.end() || it->second.size() != static_cast<size_t>(hunting::kCells)) return kNaN;
    const int kind = s->kind_of_module[i];
    ok += prediction ? Bit(checks::CheckPredictionMap(kind, it->second).ok())
                     : Bit(checks::CheckValueMap(kind, it->second).ok());
  }
  if (all) return Bit(ok == s->modules);
  return static_cast<double>(ok) / s->modules;
}

double LearningTrial(const Input& in) {
  if (in.trials.upright.empty()) return kNaN;
  return checks::LearningTrial(in.trials.upright);
}

bool Learned(const Input& in) { return LearningTrial(in) <= checks::kLearnedWithin; }

// SPEC 8, Fig. 5 at the latest model snapshot; `learned_only`: NaN on a seed
// that did not learn (the band is stated for the seeds that learned).
absl::StatusOr<double> Figure5(const Input& in, bool learned_only) {
  if (std::isnan(LearningTrial(in))) return kNaN;
  if (learned_only && !Learned(in)) return kNaN;
  MMRL_ASSIGN_OR_RETURN(auto snaps, LatestSnapshots(in, "model"));
  const auto& arrays = snaps["model"];
  if (arrays.empty()) return kNaN;
  const checks::ControlCost cost{in.spec.pendulum().control_cost(), in.spec.mlqc().learn_r()};
  std::vector<checks::ModuleModel> models;
  for (const auto& [module, values] : arrays) {
    if (std::optional<checks::ModuleModel> m = checks::ReadModuleModel(module, values, cost)) {
      models.push_back(*m);
    }
  }
  return Bit(checks::CheckFigure5(models, in.spec.mlqc().tau()).ok);
}

// Per module, a21 or b per trial (NaN where not stored).
absl::StatusOr<std::vector<std::vector<double>>> ModuleSeries(const Input& in,
                                                              std::string_view name) {
  std::vector<std::vector<double>> out;
  const size_t T = in.trials.steps.size();
  MMRL_RETURN_IF_ERROR(
      in.reader.ForEachA21AndB(in.row.run_id, [&](const store::ModuleMetricRow& r) {
        if (r.name != name || r.module < 0 || r.module > 1024 || r.trial < 1 ||
            static_cast<size_t>(r.trial) > T)
          return;
        if (static_cast<int>(out.size()) <= r.module) out.resize(r.module + 1);
        std::vector<double>& m = out[r.module];
        if (m.empty()) m.assign(T, kNaN);
        m[r.trial - 1] = r.value.value_or(kNaN);
      }));
  return out;
}

// Every module's value at trial t; nullopt unless each has one.
std::optional<std::vector<double>> AtTrial(const std::vector<std::vector<double>>& series, int t) {
  if (series.empty() || t < 1) return std::nullopt;
  std::vector<double> out;
  for (const std::vector<double>& m : series) {
    if (t > static_cast<int>(m.size()) || std::isnan(m[t - 1])) return std::nullopt;
    out.push_back(m[t - 1]);
  }
  return out;
}

int SwitchTrial(const Input& in) { return in.spec.pendulum().switch_trial(); }

absl::StatusOr<double> Figure8Split(const Input& in, bool two_two) {
  MMRL_ASSIGN_OR_RETURN(auto a21, ModuleSeries(in, "a21"));
  const std::optional<std::vector<double>> at = AtTrial(a21, SwitchTrial(in));
  if (!at) return kNaN;
  const checks::SignSplit split = checks::SplitOfA21(*at);
  return Bit(two_two ? split.two_two() : split.both_sides());
}

// The mean over trials first..last of condition `condition` of the average
// reward (reward / (steps dt)), as the report's dashboard/sections/pendulum.cc
// WindowMean; NaN if none.
double AverageReward(const Input& in, int first, int last, int condition) {
  const double dt = in.spec.pendulum().dt();
  double sum = 0;
  int n = 0;
  const int T = static_cast<int>(in.trials.reward.size());
  for (int k = std::max(1, first); k <= last && k <= T; ++k) {
    if (in.trials.condition.empty() || in.trials.condition[k - 1] != condition) continue;
    const double r = in.trials.reward[k - 1], steps = in.trials.steps[k - 1];
    if (std::isnan(r) || !(steps > 0)) continue;
    sum += r / (steps * dt);
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

// The last 20 trials after the switch (dashboard/sections/fig8.cc MeasureGoals).
int LateFirst(const Input& in) {
  const int T = static_cast<int>(in.trials.steps.size());
  return std::max(SwitchTrial(in) + 1, T - 19);
}

const std::map<std::string, CheckFn>& Registry() {
  static const auto* registry = new std::map<std::string, CheckFn>{
      {"hunting-specialised",
       [](const Input& in) -> absl::StatusOr<double> {
         MMRL_ASSIGN_OR_RETURN(auto s, Specialisation(in));
         return s ? Bit(s->one_to_one) : kNaN;
       }},
      {"hunting-specialised-f90",
       [](const Input& in) -> absl::StatusOr<double> {
         MMRL_ASSIGN_OR_RETURN(auto s, Specialisation(in));
         return s ? Bit(s->one_to_one && s->min_own_likelihood >= 0.9) : kNaN;
       }},
      {"fig3-prediction", [](const Input& in) { return Figure3(in, true, false); }},
      {"fig3-value", [](const Input& in) { return Figure3(in, false, false); }},
      {"fig3-prediction-all", [](const Input& in) { return Figure3(in, true, true); }},
      {"fig3-value-all", [](const Input& in) { return Figure3(in, false, true); }},
      {"fig5-band", [](const Input& in) { return Figure5(in, true); }},
      {"fig5-band-any", [](const Input& in) { return Figure5(in, false); }},
      {"fig7-learned-by-40",
       [](const Input& in) -> absl::StatusOr<double> {
         const double L = LearningTrial(in);
         if (!(L <= checks::kLearnedWithin)) return kNaN;
         return Bit(L <= 40);
       }},
      {"fig7-retention",
       [](const Input& in) -> absl::StatusOr<double> {
         // SPEC 5.8, 8: retention of a learned run, its last 10 trials
         // (91-100 of a 100-trial run), as dashboard/sections/fig7.h.
         if (!Learned(in)) return kNaN;
         const int T = static_cast<int>(in.trials.upright.size());
         return checks::SuccessFraction(in.trials.upright, std::max(1, T - 9), T);
       }},
      {"fig8-both-sides", [](const Input& in) { return Figure8Split(in, false); }},
      {"fig8-two-two", [](const Input& in) { return Figure8Split(in, true); }},
      {"fig8-b-not-collapsed",
       [](const Input& in) -> absl::StatusOr<double> {
         if (!in.spec.mlqc().learn_b()) return kNaN;
         MMRL_ASSIGN_OR_RETURN(auto b, ModuleSeries(in, "b"));
         const std::optional<std::vector<double>> at = AtTrial(b, SwitchTrial(in));
         if (!at) return kNaN;
         return Bit(checks::BNotCollapsed(*std::max_element(at->begin(), at->end())));
       }},
      {"fig8-cover",
       [](const Input& in) -> absl::StatusOr<double> {
         const int T = static_cast<int>(in.trials.steps.size());
         if (T <= SwitchTrial(in)) return kNaN;
         MMRL_ASSIGN_OR_RETURN(auto a21, ModuleSeries(in, "a21"));
         const std::optional<std::vector<double>> at = AtTrial(a21, T);
         if (!at) return kNaN;
         return Bit(checks::CoverageOfA21(*at).ok());
       }},
      {"fig8-short-reward-early",
       [](const Input& in) -> absl::StatusOr<double> {
         const int s = SwitchTrial(in);
         return AverageReward(in, std::max(1, s - 9), s, 0);
       }},
      {"fig8-short-reward-late",
       [](const Input& in) -> absl::StatusOr<double> {
         const int T = static_cast<int>(in.trials.steps.size());
         if (T <= SwitchTrial(in)) return kNaN;
         return AverageReward(in, LateFirst(in), T, 0);
       }},
      {"fig8-long-upright-late",
       [](const Input& in) -> absl::StatusOr<double> {
         const int T = static_cast<int>(in.trials.steps.size());
         if (T <= SwitchTrial(in) || in.trials.upright.empty()) return kNaN;
         return checks::SuccessFraction(in.trials.upright, LateFirst(in), T, in.trials.condition,
                                        1);
       }},
  };
  return *registry;
}

}  // namespace

absl::StatusOr<double> RunCheckValue(const std::string& name, store::ResultsReader& reader,
                                     const store::DoneRunRow& row, const v1::RunSpec& spec,
                                     const RunTrials& trials) {
  auto it = Registry().find(name);
  if (it == Registry().end()) {
    return absl::InvalidArgumentError(absl::StrCat("statistic.check: '", name,
                                                   "' is computed by no check of this build (",
                                                   absl::StrJoin(ComputedChecks(), ", "), ")"));
  }
  v1::RunSpec resolved = spec;
  if (!runner::Resolve(&resolved).ok()) return kNaN;  // not readable by this build
  return it->second(Input{reader, row, resolved, trials});
}

std::vector<std::string> ComputedChecks() {
  std::vector<std::string> out;
  for (const auto& [name, fn] : Registry()) out.push_back(name);
  return out;
}

}  // namespace mmrl::claims
