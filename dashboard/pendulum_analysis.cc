#include "dashboard/pendulum_analysis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/pendulum/pendulum_env.h"

namespace mmrl::dashboard {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

// The mean of per-seed fractions (retention, share of trials swung up) with
// its Student-t interval clipped to [0, 1], where a fraction lives: with a
// few seeds near 1 the unclipped interval would claim more than every trial.
MeanInterval FractionInterval(std::span<const double> fractions) {
  MeanInterval m = StudentTInterval(fractions);
  if (m.n >= 2) {
    m.lo = std::clamp(m.lo, 0.0, 1.0);
    m.hi = std::clamp(m.hi, 0.0, 1.0);
  }
  return m;
}

// Mean over trials first..last (1-based) on `condition` (-1: any) of the
// average reward reward / (steps dt), or with `success` the fraction swung up
// (checks::SuccessFraction); NaN if none.
double WindowMean(const RunInfo& run, const RunAggregate& agg, int first, int last, int condition,
                  bool success) {
  if (success) {
    const int n = std::min(agg.trial_reward.size(), agg.trial_upright.size());
    const std::span<const double> upright(agg.trial_upright.data(), n);
    if (condition < 0) return checks::SuccessFraction(upright, first, last);
    return checks::SuccessFraction(upright, first, last, agg.trial_condition, condition);
  }
  double sum = 0;
  int n = 0;
  for (int k = std::max(1, first); k <= last && k <= static_cast<int>(agg.trial_reward.size());
       ++k) {
    if (condition >= 0 && agg.trial_condition[k - 1] != condition) continue;
    if (std::isnan(agg.trial_reward[k - 1]) || agg.trial_steps[k - 1] <= 0) continue;
    sum += agg.trial_reward[k - 1] / (agg.trial_steps[k - 1] * run.dt);
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

// Every module's value at trial t (1-based) of per-module series; false if
// one is missing (NaN or too short).
bool AtTrial(const std::vector<std::vector<double>>& series, int t, std::vector<double>* out) {
  out->clear();
  for (const std::vector<double>& m : series) {
    if (t > static_cast<int>(m.size()) || std::isnan(m[t - 1])) return false;
    out->push_back(m[t - 1]);
  }
  return true;
}

bool Stationary(const ReportData& data, const Group& g) {
  for (int r : g.runs) {
    if (data.runs[r].switch_trial > 0) return false;
  }
  return true;
}
}  // namespace

Figure7Groups PickFigure7Groups(const ReportData& data) {
  Figure7Groups f;
  // Is group a a better pick than b? The figure7 sweep, then most seeds, then
  // the trial count closest to 100 (at least 100), then the first.
  auto better = [&](int a, int b, bool longest, const char* sweep = "figure7") {
    if (b < 0) return true;
    const Group &ga = data.groups[a], &gb = data.groups[b];
    if (longest && ga.trials != gb.trials) return ga.trials > gb.trials;
    if ((ga.sweep == sweep) != (gb.sweep == sweep)) return ga.sweep == sweep;
    const bool a_b1 = data.runs[ga.runs.front()].preset == "b1";
    const bool b_b1 = data.runs[gb.runs.front()].preset == "b1";
    if (a_b1 != b_b1) return a_b1;
    if (ga.runs.size() != gb.runs.size()) return ga.runs.size() > gb.runs.size();
    const bool a100 = ga.trials >= 100, b100 = gb.trials >= 100;
    if (a100 != b100) return a100;
    return a100 ? ga.trials < gb.trials : ga.trials > gb.trials;
  };
  for (size_t i = 0; i < data.groups.size(); ++i) {
    const Group& g = data.groups[i];
    const int gi = static_cast<int>(i);
    if (g.experiment != "pendulum" || g.runs.empty() || !Stationary(data, g)) continue;
    if (g.agent == "mlqc") {
      const RunInfo& run = data.runs[g.runs.front()];
      if (run.exact_init) continue;
      for (int k = 0; k < 3; ++k) {
        if (run.modules != kFigure7Modules[k]) continue;
        if (better(gi, f.mlqc[k], false)) f.mlqc[k] = gi;
        if (run.preset == "b2" && better(gi, f.b2[k], false, "figure7-b2")) f.b2[k] = gi;
      }
    } else if (g.agent == "actor-critic") {
      if (better(gi, f.ac, false)) f.ac = gi;
      if (better(gi, f.ac_long, true)) f.ac_long = gi;
    }
  }
  return f;
}

LearningSummary SummariseLearning(const ReportData& data, int group, double within) {
  LearningSummary s;
  std::vector<double> learned_l;
  for (int r : data.groups[group].runs) {
    const double L = data.aggregates[r].trials_to_criterion;
    if (std::isnan(L)) continue;
    s.per_seed.push_back(L);
    if (L <= within) learned_l.push_back(L);
  }
  s.n = static_cast<int>(s.per_seed.size());
  s.learned = static_cast<int>(learned_l.size());
  if (s.n > 0) {
    s.learned_ci = WilsonInterval(s.learned, s.n);
    s.median_all = MedianWithInterval(s.per_seed).median;
  }
  if (!learned_l.empty()) s.median_learned = MedianWithInterval(learned_l).median;
  const int T = data.groups[group].trials;
  s.retention_last = T;
  s.retention_first = std::max(1, T - 9);
  for (int r : data.groups[group].runs) {
    const RunAggregate& agg = data.aggregates[r];
    if (!(agg.trials_to_criterion <= within) || agg.trial_upright.empty()) continue;
    const double f =
        WindowMean(data.runs[r], agg, s.retention_first, s.retention_last, -1, /*success=*/true);
    if (!std::isnan(f)) s.retention_per_seed.push_back(f);
  }
  s.retention = FractionInterval(s.retention_per_seed);
  return s;
}

int PickFigure8Group(const ReportData& data) {
  int best = -1;
  for (size_t i = 0; i < data.groups.size(); ++i) {
    const Group& g = data.groups[i];
    if (g.experiment != "pendulum" || g.agent != "mlqc" || g.runs.empty() ||
        data.runs[g.runs.front()].switch_trial <= 0)
      continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const Group& b = data.groups[best];
    if ((g.sweep == "figure8") != (b.sweep == "figure8")) {
      if (g.sweep == "figure8") best = static_cast<int>(i);
    } else if (g.runs.size() > b.runs.size()) {
      best = static_cast<int>(i);
    }
  }
  return best;
}

Figure8Split MeasureFigure8(const ReportData& data, int group) {
  Figure8Split s;
  const Group& g = data.groups[group];
  s.switch_trial = data.runs[g.runs.front()].switch_trial;
  s.reward_last = s.switch_trial;
  s.reward_first = std::max(1, s.switch_trial - 9);
  std::vector<double> rewards;
  std::map<std::string, int> splits;
  for (int r : g.runs) {
    const RunInfo& run = data.runs[r];
    const RunAggregate& agg = data.aggregates[r];
    const int t = s.switch_trial;
    if (!agg.a21.empty() && t >= 1) {
      std::vector<double> at_switch;
      if (AtTrial(agg.a21, t, &at_switch)) {
        const checks::SignSplit split = checks::SplitOfA21(at_switch);
        ++s.n;
        s.both_sides += split.both_sides() ? 1 : 0;
        s.two_two += split.two_two() ? 1 : 0;
        ++splits[absl::StrFormat("%d+%d", split.negative, split.positive)];
      }
    }
    double sum = 0;
    int n = 0;
    for (int k = s.reward_first; k <= s.reward_last; ++k) {
      if (k > static_cast<int>(agg.trial_reward.size()) || agg.trial_condition[k - 1] != 0 ||
          std::isnan(agg.trial_reward[k - 1]) || agg.trial_steps[k - 1] <= 0)
        continue;
      sum += agg.trial_reward[k - 1] / (agg.trial_steps[k - 1] * run.dt);
      ++n;
    }
    if (n > 0) rewards.push_back(sum / n);
  }
  for (const auto& [k, v] : splits)
    absl::StrAppend(&s.splits, s.splits.empty() ? "" : ", ", k, " x", v);
  s.reward = StudentTInterval(rewards);

  // The learned b at the switch trial (floor).
  const RunInfo& first = data.runs[g.runs.front()];
  s.learn_b = first.learn_b;
  s.b_floor = first.b_floor;
  for (int r : g.runs) {
    const RunAggregate& agg = data.aggregates[r];
    const int t = s.switch_trial;
    if (agg.b.empty() || t < 1) continue;
    std::vector<double> b_at_switch;
    if (!AtTrial(agg.b, t, &b_at_switch)) continue;
    double b_max = -INFINITY;
    for (double b : b_at_switch) b_max = std::max(b_max, b);
    ++s.b_n;
    s.b_ok += checks::BNotCollapsed(b_max) ? 1 : 0;
    s.b_max_min = std::isnan(s.b_max_min) ? b_max : std::min(s.b_max_min, b_max);
  }

  // Goals at the last trial.
  s.last_trial = g.trials;
  s.late_first = std::max(s.switch_trial + 1, s.last_trial - 19);
  s.early_last = std::min(s.last_trial, s.switch_trial + 20);
  std::vector<double> short_reward, short_success, long_success, long_early, long_late, change;
  for (int r : g.runs) {
    const RunInfo& run = data.runs[r];
    const RunAggregate& agg = data.aggregates[r];
    const int T = s.last_trial;
    if (!agg.a21.empty()) {
      std::vector<double> at_last;
      if (AtTrial(agg.a21, T, &at_last)) {
        const checks::RegimeCoverage cover = checks::CoverageOfA21(at_last);
        std::string values;
        for (double a : at_last)
          absl::StrAppend(&values, values.empty() ? "" : " ", absl::StrFormat("%+.2f", a));
        ++s.cover_n;
        s.covered += cover.ok() ? 1 : 0;
        absl::StrAppend(&s.cover_detail, s.cover_detail.empty() ? "" : "; ", "seed ", run.seed,
                        " (", values, ") ",
                        cover.ok() ? "ok" : absl::StrCat("no ", cover.missing()));
      }
    }
    const auto push = [](std::vector<double>* v, double x) {
      if (!std::isnan(x)) v->push_back(x);
    };
    push(&short_reward, WindowMean(run, agg, s.late_first, T, 0, false));
    push(&long_early, WindowMean(run, agg, s.switch_trial + 1, s.early_last, 1, false));
    push(&long_late, WindowMean(run, agg, s.late_first, T, 1, false));
    const double e = WindowMean(run, agg, s.switch_trial + 1, s.early_last, 1, false);
    const double l = WindowMean(run, agg, s.late_first, T, 1, false);
    if (!std::isnan(e) && !std::isnan(l)) change.push_back(l - e);
    if (!agg.trial_upright.empty()) {
      push(&short_success, WindowMean(run, agg, s.late_first, T, 0, true));
      push(&long_success, WindowMean(run, agg, s.late_first, T, 1, true));
    }
  }
  s.short_reward_late = StudentTInterval(short_reward);
  s.short_success_late = FractionInterval(short_success);
  s.long_success_late = FractionInterval(long_success);
  s.long_reward_early = StudentTInterval(long_early);
  s.long_reward_late = StudentTInterval(long_late);
  s.long_reward_change = StudentTInterval(change);
  return s;
}

std::optional<ModuleModel> ParseModuleModel(const SnapshotArray& a, const RunInfo& run) {
  if (a.kind != "model") return std::nullopt;
  return checks::ReadModuleModel(a.module, a.values, {run.control_cost, run.learn_r});
}

Figure56Groups PickFigure56Groups(const ReportData& data) {
  std::map<int, int> snapshot_trials;  // group -> snapshot trials of its first run
  for (const ReportData::GroupSnapshots& gs : data.other_snapshots) {
    for (const SnapshotArray& a : gs.arrays) {
      if (a.kind == "model") {
        ++snapshot_trials[gs.group];
        break;
      }
    }
  }
  Figure56Groups f;
  auto better = [&](int a, int b, const char* sweep = "figure4-6") {
    if (b < 0) return true;
    const Group &ga = data.groups[a], &gb = data.groups[b];
    if ((ga.sweep == sweep) != (gb.sweep == sweep)) return ga.sweep == sweep;
    if (snapshot_trials[a] != snapshot_trials[b]) return snapshot_trials[a] > snapshot_trials[b];
    return ga.runs.size() > gb.runs.size();
  };
  for (const auto& [g, n] : snapshot_trials) {
    const Group& group = data.groups[g];
    if (group.experiment != "pendulum" || group.agent != "mlqc" || group.runs.empty() ||
        !Stationary(data, group) || n == 0)
      continue;
    const RunInfo& run = data.runs[group.runs.front()];
    if (run.exact_init) {
      if (run.modules == 2 && better(g, f.exact, "figure5-exact")) f.exact = g;
      continue;
    }
    int* slot = run.modules == 2 ? &f.fig5 : run.modules == 8 ? &f.fig6 : nullptr;
    if (slot != nullptr && better(g, *slot)) *slot = g;
  }
  return f;
}

Figure56Check CheckFigure56(const ReportData& data, int group) {
  Figure56Check c;
  c.group = group;
  for (int r : data.groups[group].runs) {
    const ReportData::RunSnapshots* latest = nullptr;
    for (const ReportData::RunSnapshots& rs : data.latest_models) {
      if (rs.run == r) latest = &rs;
    }
    if (latest == nullptr) continue;
    const RunInfo& run = data.runs[r];
    Figure56Seed s;
    s.run = r;
    s.seed = run.seed;
    s.L = data.aggregates[r].trials_to_criterion;
    s.learned = s.L <= kLearnedWithinTrials;
    s.snapshot_trial = latest->trial;
    std::vector<ModuleModel> models;
    for (const SnapshotArray& a : latest->arrays) {
      if (std::optional<ModuleModel> m = ParseModuleModel(a, run)) models.push_back(*m);
    }
    const checks::Figure5Seed band = checks::CheckFigure5(models, run.tau);
    s.modules = band.modules;
    s.bottom = band.bottom;
    s.top = band.top;
    s.ok = band.ok;
    if (s.ok && s.learned) {
      for (const ModuleModel& m : models) {
        if (IsBottomModule(m)) {
          c.bottom_a21.Add(m.a21);
          c.bottom_cl.Add(m.cl_max_re);
        } else if (IsTopModule(m, run.tau)) {
          c.top_a21.Add(m.a21);
          c.top_cl.Add(m.cl_max_re);
          c.top_peak_off.Add(checks::PeakOffPi(m));
        }
      }
    }
    if (!s.ok && !models.empty()) {
      // What fails: the module closest to each role (lowest / highest a21).
      const ModuleModel* lo = &models[band.lowest];
      const ModuleModel* hi = &models[band.highest];
      if (s.bottom == 0) {
        absl::StrAppend(&s.why, absl::StrFormat("no bottom (lowest a21 %+.2f, Q_tt %+.2f, max Re "
                                                "%s)",
                                                lo->a21, lo->q_tt, Fmt(lo->cl_max_re, 2)));
      }
      if (s.top == 0) {
        absl::StrAppend(&s.why, s.why.empty() ? "" : "; ",
                        absl::StrFormat("no top (highest a21 %+.2f, Q_tt %+.2f, peak %s, max Re "
                                        "%s vs 1/(2 tau) %.2f)",
                                        hi->a21, hi->q_tt, Fmt(hi->peak, 2), Fmt(hi->cl_max_re, 2),
                                        1 / (2 * run.tau)));
      }
    }
    c.learned += s.learned ? 1 : 0;
    c.learned_ok += (s.learned && s.ok) ? 1 : 0;
    c.all_ok += s.ok ? 1 : 0;
    c.seeds.push_back(std::move(s));
  }
  return c;
}

}  // namespace mmrl::dashboard
