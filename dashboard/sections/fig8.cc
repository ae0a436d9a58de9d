// Figure 8: the non-stationary MLQC group (switch_trial > 0): a21 of every
// module and run, the average reward reward/(steps dt) per trial with the
// switch marked, and the section lines at the snapshot trials; the scorecard
// rows of SPEC 8's Fig. 8 floor (split at the switch, reward on trials 41-50,
// the learned b) and goals (2+2, regime coverage, the short and the long
// pendulum after the switch).
#include "dashboard/sections/fig8.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/pendulum/pendulum_run.h"
#include "dashboard/html.h"
#include "dashboard/pendulum_optimum.h"
#include "dashboard/section.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {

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

namespace {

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

// The floor at the switch trial: the signs of a21, and the average reward of
// the short pendulum on the 10 trials before it.
void MeasureSplit(const ReportData& data, const Group& g, Figure8Split* s) {
  s->reward_last = s->switch_trial;
  s->reward_first = std::max(1, s->switch_trial - 9);
  std::vector<double> rewards;
  std::map<std::string, int> splits;
  for (int r : g.runs) {
    const RunAggregate& agg = data.aggregates[r];
    const int t = s->switch_trial;
    std::vector<double> at_switch;
    if (!agg.a21.empty() && t >= 1 && AtTrial(agg.a21, t, &at_switch)) {
      const checks::SignSplit split = checks::SplitOfA21(at_switch);
      ++s->n;
      s->both_sides += split.both_sides() ? 1 : 0;
      s->two_two += split.two_two() ? 1 : 0;
      ++splits[absl::StrFormat("%d+%d", split.negative, split.positive)];
    }
    const double v = WindowMean(data.runs[r], agg, s->reward_first, s->reward_last, 0, false);
    if (!std::isnan(v)) rewards.push_back(v);
  }
  for (const auto& [k, v] : splits)
    absl::StrAppend(&s->splits, s->splits.empty() ? "" : ", ", k, " x", v);
  s->reward = StudentTInterval(rewards);
}

// The floor's learned b at the switch trial.
void MeasureB(const ReportData& data, const Group& g, Figure8Split* s) {
  const RunInfo& first = data.runs[g.runs.front()];
  s->learn_b = first.learn_b;
  s->b_floor = first.b_floor;
  for (int r : g.runs) {
    const RunAggregate& agg = data.aggregates[r];
    const int t = s->switch_trial;
    if (agg.b.empty() || t < 1) continue;
    std::vector<double> b_at_switch;
    if (!AtTrial(agg.b, t, &b_at_switch)) continue;
    double b_max = -INFINITY;
    for (double b : b_at_switch) b_max = std::max(b_max, b);
    ++s->b_n;
    s->b_ok += checks::BNotCollapsed(b_max) ? 1 : 0;
    s->b_max_min = std::isnan(s->b_max_min) ? b_max : std::min(s->b_max_min, b_max);
  }
}

// The goals' regime coverage at the last trial of one run.
void MeasureCoverage(const RunInfo& run, const RunAggregate& agg, int T, Figure8Split* s) {
  std::vector<double> at_last;
  if (agg.a21.empty() || !AtTrial(agg.a21, T, &at_last)) return;
  const checks::RegimeCoverage cover = checks::CoverageOfA21(at_last);
  std::string values;
  for (double a : at_last)
    absl::StrAppend(&values, values.empty() ? "" : " ", absl::StrFormat("%+.2f", a));
  ++s->cover_n;
  s->covered += cover.ok() ? 1 : 0;
  absl::StrAppend(&s->cover_detail, s->cover_detail.empty() ? "" : "; ", "seed ", run.seed, " (",
                  values, ") ", cover.ok() ? "ok" : absl::StrCat("no ", cover.missing()));
}

// The goals at the last trial: coverage, and the short and long pendulum over
// the last 20 trials against the first 20 after the switch.
void MeasureGoals(const ReportData& data, const Group& g, Figure8Split* s) {
  s->last_trial = g.trials;
  s->late_first = std::max(s->switch_trial + 1, s->last_trial - 19);
  s->early_last = std::min(s->last_trial, s->switch_trial + 20);
  std::vector<double> short_reward, short_success, long_success, long_early, long_late, change;
  const auto push = [](std::vector<double>* v, double x) {
    if (!std::isnan(x)) v->push_back(x);
  };
  for (int r : g.runs) {
    const RunInfo& run = data.runs[r];
    const RunAggregate& agg = data.aggregates[r];
    const int T = s->last_trial;
    MeasureCoverage(run, agg, T, s);
    push(&short_reward, WindowMean(run, agg, s->late_first, T, 0, false));
    const double e = WindowMean(run, agg, s->switch_trial + 1, s->early_last, 1, false);
    const double l = WindowMean(run, agg, s->late_first, T, 1, false);
    push(&long_early, e);
    push(&long_late, l);
    if (!std::isnan(e) && !std::isnan(l)) change.push_back(l - e);
    if (!agg.trial_upright.empty()) {
      push(&short_success, WindowMean(run, agg, s->late_first, T, 0, true));
      push(&long_success, WindowMean(run, agg, s->late_first, T, 1, true));
    }
  }
  s->short_reward_late = StudentTInterval(short_reward);
  s->short_success_late = FractionInterval(short_success);
  s->long_success_late = FractionInterval(long_success);
  s->long_reward_early = StudentTInterval(long_early);
  s->long_reward_late = StudentTInterval(long_late);
  s->long_reward_change = StudentTInterval(change);
}

}  // namespace

Figure8Split MeasureFigure8(const ReportData& data, int group) {
  Figure8Split s;
  const Group& g = data.groups[group];
  s.switch_trial = data.runs[g.runs.front()].switch_trial;
  MeasureSplit(data, g, &s);
  MeasureB(data, g, &s);
  MeasureGoals(data, g, &s);
  return s;
}

namespace {

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

// The floor at the switch trial: both signs, a 2+2 split, the short
// pendulum's average reward on trials 41-50.
void AppendFloorClaims(const ReportData& data, int f8, const Figure8Split& split,
                       std::vector<ClaimResult>* out) {
  ClaimResult c{"Fig. 8", "Before the switch the modules take both signs of a21.",
                ">= 9/10 runs with a module of a21 < 0 and one of a21 > 0 at the switch trial "
                "(floor)",
                "", Verdict::kNotRun};
  ClaimResult d{"Fig. 8", "At the switch the 4 modules split 2+2 between the bottom and the top.",
                ">= 4/10 runs with a 2+2 split at the switch trial (floor; goal >= 6/10)", "",
                Verdict::kNotRun};
  ClaimResult e{"Fig. 8", "The short pendulum {1,1} is swung up in the stationary phase.",
                "average reward (1/trial time) of r dt on trials 41-50, mean over runs >= +0.2 "
                "(floor)",
                "", Verdict::kNotRun};
  c.keys = {"figure8/both-sides"};
  d.keys = {"figure8/two-two-floor"};
  e.keys = {"figure8/short-reward-before-switch"};
  if (f8 >= 0) {
    const std::string where =
        absl::StrFormat(" at trial %d [%s]", split.switch_trial, GroupLabel(data, f8));
    if (split.n == 0) {
      c.measured = d.measured =
          "no run of the group has a21 of every module at the switch trial" + where;
      c.verdict = d.verdict = Verdict::kNotMeasurable;
    } else {
      const Interval both = WilsonInterval(split.both_sides, split.n);
      const Interval two = WilsonInterval(split.two_two, split.n);
      c.measured = absl::StrFormat(
          "%d/%d runs (Wilson 95%% [%s, %s]); splits (a21<0 + a21>0): "
          "%s%s",
          split.both_sides, split.n, Fmt(both.lo, 2), Fmt(both.hi, 2), split.splits, where);
      d.measured = absl::StrFormat("%d/%d runs (Wilson 95%% [%s, %s])%s", split.two_two, split.n,
                                   Fmt(two.lo, 2), Fmt(two.hi, 2), where);
      c.verdict = HeldIf(split.both_sides >= 0.9 * split.n);
      d.verdict = HeldIf(split.two_two >= 0.4 * split.n);
    }
    if (split.reward.n == 0) {
      e.measured = "no run of the group has trials 41-50 on {1,1}";
      e.verdict = Verdict::kNotMeasurable;
    } else {
      e.measured = absl::StrFormat("%s [%s, %s] (n=%d; trials %d-%d)", Fmt(split.reward.mean, 3),
                                   Fmt(split.reward.lo, 3), Fmt(split.reward.hi, 3), split.reward.n,
                                   split.reward_first, split.reward_last);
      e.verdict = HeldIf(split.reward.mean >= 0.2);
    }
  }
  out->push_back(c);
  out->push_back(d);
  out->push_back(e);
}

// The floor's learned b, and the goal's 2+2 split, at the switch trial.
void AppendSwitchClaims(const ReportData& data, int f8, const Figure8Split& split,
                        std::vector<ClaimResult>* out) {
  ClaimResult b{"Fig. 8", "A learned torque gain b does not collapse in the stationary phase.",
                absl::StrFormat("floor: >= 9/10 runs whose largest module b at the switch trial "
                                "is >= %.1f (b floor 0.02, true b 1; [A] the reading of "
                                "tests/experiments/pendulum_figures_test.cc)",
                                kBNotCollapsed),
                "", Verdict::kNotRun};
  ClaimResult two{"Fig. 8", "At the switch the 4 modules split 2+2 (the paper: six of ten runs).",
                  "goal: >= 6/10 runs with a 2+2 split at the switch trial", "", Verdict::kNotRun};
  b.keys = {"figure8/b-not-collapsed"};
  two.keys = {"figure8/two-two-six-of-ten"};
  if (f8 >= 0) {
    const std::string where = absl::StrFormat(" [%s]", GroupLabel(data, f8));
    if (!split.learn_b) {
      b.measured = "the group holds b at its task value (learn_b false)" + where;
      b.verdict = Verdict::kNotMeasurable;
    } else if (split.b_n == 0) {
      b.measured = "no run has b of every module at the switch trial (module_metrics 'b')";
      b.verdict = Verdict::kNotMeasurable;
    } else {
      b.measured = absl::StrFormat(
          "%d/%d runs; smallest over runs of the largest b: %s (floor %s) at trial %d%s",
          split.b_ok, split.b_n, Fmt(split.b_max_min, 3), Fmt(split.b_floor, 3), split.switch_trial,
          where);
      b.verdict = HeldIf(split.b_ok >= 0.9 * split.b_n);
    }
    if (split.n > 0) {
      const Interval ci = WilsonInterval(split.two_two, split.n);
      two.measured =
          absl::StrFormat("%d/%d runs (Wilson 95%% [%s, %s]) at trial %d%s", split.two_two, split.n,
                          Fmt(ci.lo, 2), Fmt(ci.hi, 2), split.switch_trial, where);
      two.verdict = HeldIf(split.two_two >= 0.6 * split.n);
    } else {
      two.measured = "no run has a21 of every module at the switch trial" + where;
      two.verdict = Verdict::kNotMeasurable;
    }
  }
  out->push_back(b);
  out->push_back(two);
}

// The goals at the last trial (measured with runs that go past the switch):
// regime coverage, the short pendulum keeps and the long one gets swung up.
void MeasureLateClaims(const Figure8Split& split, const std::string& where, ClaimResult* cover,
                       ClaimResult* keep, ClaimResult* up) {
  const std::string window = absl::StrFormat(" (trials %d-%d)", split.late_first, split.last_trial);
  if (split.cover_n == 0) {
    cover->measured = "no run has a21 of every module at the last trial" + where;
    cover->verdict = Verdict::kNotMeasurable;
  } else {
    const Interval ci = WilsonInterval(split.covered, split.cover_n);
    cover->measured = absl::StrFormat("%d/%d runs (Wilson 95%% [%s, %s]) at trial %d: %s%s",
                                      split.covered, split.cover_n, Fmt(ci.lo, 2), Fmt(ci.hi, 2),
                                      split.last_trial, split.cover_detail, where);
    cover->verdict = HeldIf(split.covered >= 0.8 * split.cover_n);
  }
  if (split.short_reward_late.n == 0) {
    keep->measured = "no {1,1} trial in the window" + window + where;
    keep->verdict = Verdict::kNotMeasurable;
  } else {
    keep->measured = absl::StrFormat(
        "average reward %s%s; fraction swung up (upright_time >= 10 s) %s; trials 41-50: "
        "%s%s",
        FormatMeanInterval(split.short_reward_late, 3), window,
        FormatMeanInterval(split.short_success_late, 2), Fmt(split.reward.mean, 3), where);
    keep->verdict = HeldIf(split.short_reward_late.mean >= 0.2);
  }
  if (split.long_success_late.n == 0) {
    up->measured = "no long trial with upright_time in the window" + window + where;
    up->verdict = Verdict::kNotMeasurable;
  } else {
    up->measured = absl::StrFormat(
        "fraction swung up %s%s; average reward on long trials %d-%d %s, on %d-%d %s, "
        "change %s%s",
        FormatMeanInterval(split.long_success_late, 2), window, split.switch_trial + 1,
        split.early_last, Fmt(split.long_reward_early.mean, 3), split.late_first, split.last_trial,
        Fmt(split.long_reward_late.mean, 3), FormatMeanInterval(split.long_reward_change, 3),
        where);
    up->verdict = HeldIf(split.long_success_late.mean >= 0.5);
  }
}

void AppendLateClaims(const ReportData& data, int f8, const Figure8Split& split,
                      std::vector<ClaimResult>* out) {
  ClaimResult cover{"Fig. 8",
                    "At trial 200 the 4 modules cover the 4 regimes (short and long pendulum, "
                    "bottom and top).",
                    "goal: >= 8/10 runs whose a21 at the last trial has a module in each of "
                    "short |a21| in [4, 14] and long |a21| in [0.3, 2.5], both signs",
                    "", Verdict::kNotRun};
  ClaimResult keep{"Fig. 8", "The short pendulum keeps swinging up after the switch.",
                   "goal: average reward on {1,1} trials 181-200, mean over runs >= +0.2 ([A] "
                   "the phase-1 floor band reapplied; SPEC 8 gives no number)",
                   "", Verdict::kNotRun};
  ClaimResult up{"Fig. 8", "The long pendulum {0.2,10} is swung up after learning.",
                 "goal: fraction of long trials 181-200 with upright_time >= 10 s, mean over "
                 "runs >= 0.5 ([A] SPEC 8 asks to report it and the change in average reward "
                 "from long trials 51-70)",
                 "", Verdict::kNotRun};
  cover.keys = {"figure8/regimes-covered"};
  keep.keys = {"figure8/short-keeps-swinging"};
  up.keys = {"figure8/long-swung-up"};
  if (f8 >= 0) {
    const std::string where = absl::StrFormat(" [%s]", GroupLabel(data, f8));
    if (split.last_trial <= split.switch_trial) {
      cover.measured = keep.measured = up.measured = "the runs end at the switch" + where;
      cover.verdict = keep.verdict = up.verdict = Verdict::kNotMeasurable;
    } else {
      MeasureLateClaims(split, where, &cover, &keep, &up);
    }
  }
  out->push_back(cover);
  out->push_back(keep);
  out->push_back(up);
}

std::vector<std::pair<int, int>> OptimumRuns(const ReportData& data, int f8) {
  if (f8 < 0 || data.groups[f8].runs.empty()) return {};
  const int run = data.groups[f8].runs.front();
  return {{run, 0}, {run, 1}};
}

// Both conditions' optima of the group's environment, solved in parallel.
void Prefetch(const ReportData& data, int f8) {
  PrefetchPendulumOptima(data, OptimumRuns(data, f8));
}

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                  std::vector<ClaimResult>* out) {
  const int f8 = PickFigure8Group(data);
  Prefetch(data, f8);
  const Figure8Split split = f8 >= 0 ? MeasureFigure8(data, f8) : Figure8Split();
  const size_t first = out->size();
  AppendFloorClaims(data, f8, split, out);
  AppendSwitchClaims(data, f8, split, out);
  AppendLateClaims(data, f8, split, out);
  if (f8 < 0 || data.groups[f8].runs.empty()) return;
  // The task's limits beside every measured row: what the best controller
  // reaches on each pendulum.
  const int run = data.groups[f8].runs.front();
  std::string context = OptimumContext(data, run, 0);
  if (const std::string c1 = OptimumContext(data, run, 1); !c1.empty()) {
    absl::StrAppend(&context, "; ", c1);
  }
  if (context.empty()) return;
  for (size_t i = first; i < out->size(); ++i) {
    ClaimResult& c = (*out)[i];
    if (!c.measured.empty()) absl::StrAppend(&c.measured, "; ", context);
  }
}

// (a): a line per module and run, coloured by the regime the module ends in
// (the pendulum whose slope g / l its last a21 is nearest, and its sign); the
// true slopes +-g/l of both pendulums as grey reference rules.
constexpr char kA21Spec[] = R"vl("width":440,"height":260,"title":@TITLE@,
"layer":[
 {"data":{"values":@SLOPES@},"mark":{"type":"rule","strokeDash":[2,2],"color":"#999"},
  "encoding":{"y":{"field":"y","type":"quantitative"},
   "tooltip":[{"field":"label","type":"nominal"}]}},
 {"data":{"values":@DATA@},"mark":{"type":"line","strokeWidth":1.2,"opacity":0.8},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"a21","type":"quantitative","title":"a21 (learned slope, 1/s^2)"},
   "color":{"field":"regime","type":"nominal","title":"regime at the end","sort":null,
    "scale":@REGIMES@},
   "detail":{"field":"run","type":"nominal"},
   "tooltip":[{"field":"run","type":"nominal","title":"run/module"},
    {"field":"regime","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"a21","type":"quantitative","format":".3f"}]}},
 {"data":{"values":@RULES@},"mark":{"type":"rule","strokeDash":[6,4],"color":"#555"},
  "encoding":{"x":{"field":"x","type":"quantitative"}}}
])vl";

// (f), (g): a per-trial handover metric, the mean over runs per trial, one
// series per pendulum (the trial's condition).
constexpr char kInTimeSpec[] = R"vl("width":440,"height":200,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"mark":{"type":"line","strokeWidth":1.6,"point":{"size":12}},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"v","type":"quantitative","title":@YTITLE@},
   "color":{"field":"condition","type":"nominal","title":"pendulum","sort":null,"scale":@CONDS@},
   "tooltip":[{"field":"condition","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"v","type":"quantitative","format":".3f"},{"field":"n","type":"quantitative"}]}},
 {"data":{"values":@RULES@},"mark":{"type":"rule","strokeDash":[6,4],"color":"#555"},
  "encoding":{"x":{"field":"x","type":"quantitative"}}}
])vl";

// (b): one series per condition (its trials only), thin per run, the mean
// bold; the optimum's average reward per condition dash-dotted.
constexpr char kAvgRewardSpec[] = R"vl("width":440,"height":260,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"layer":[
  {"transform":[{"filter":"datum.kind == 'seed'"}],
   "mark":{"type":"line","strokeWidth":0.8,"opacity":0.3},
   "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
    "y":{"field":"v","type":"quantitative","title":"average reward per trial (1/T) of r dt"},
    "color":{"field":"condition","type":"nominal","title":"pendulum","sort":null,"scale":@CONDS@},
    "detail":{"field":"line","type":"nominal"}}},
  {"transform":[{"filter":"datum.kind == 'mean'"}],
   "mark":{"type":"line","strokeWidth":2.2},
   "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
    "color":{"field":"condition","type":"nominal","sort":null,"scale":@CONDS@},
    "tooltip":[{"field":"condition","type":"nominal"},{"field":"trial","type":"quantitative"},
     {"field":"v","type":"quantitative","format":".3f"}]}}]},
 {"data":{"values":@OPT@},"mark":{"type":"rule","strokeDash":[8,3,2,3]},
  "encoding":{"y":{"field":"v","type":"quantitative"},
   "color":{"field":"condition","type":"nominal","sort":null,"scale":@CONDS@},
   "tooltip":[{"field":"label","type":"nominal"},{"field":"v","type":"quantitative","format":".3f"}]}},
 {"data":{"values":@RULES@},"mark":{"type":"rule","strokeDash":[6,4],"color":"#555"},
  "encoding":{"x":{"field":"x","type":"quantitative"}}},
 {"data":{"values":@RULES@},"mark":{"type":"text","align":"left","dx":4,"dy":-110},
  "encoding":{"x":{"field":"x","type":"quantitative"},"text":{"field":"label"}}}
])vl";

// The note beside the charts.
std::string Note(const ReportData& data, int f8) {
  if (!HasPendulum(data)) return kNoPendulumText;
  if (f8 < 0) {
    return "<b>not run</b>: no non-stationary MLQC pendulum group (switch_trial &gt; 0; "
           "sweeps/figure8.json).";
  }
  if (!data.has_a21) return "This store has no a21 source (module_metrics): (a) not drawn.";
  const RunInfo& r0 = data.runs[data.groups[f8].runs.front()];
  return absl::StrFormat(
      "%s: (a) a21 of every module of every run (%d runs) against the trial; (b) the average "
      "reward (1/%g s) of r dt per trial of each pendulum, one thin line per run and the mean, "
      "the task's optimum of each dash-dotted (core/pendulum/optimum.h, when drawn); (c-e) the "
      "learned "
      "section lines of the first run at its snapshot trials. Dashed rule: trial %d, after "
      "which {m, l} alternates between {%g, %g} and {%g, %g}.",
      H(GroupName(data, f8)), data.groups[f8].runs.size(), r0.trial_time, r0.switch_trial, r0.m2,
      r0.l2, r0.m, r0.l);
}

// "{1, 1}" / "{0.2, 10}": a condition's {m, l}.
std::string ConditionName(const RunInfo& run, int condition) {
  return condition == 0 ? absl::StrFormat("{%g, %g}", run.m, run.l)
                        : absl::StrFormat("{%g, %g}", run.m2, run.l2);
}

// The regime a module of `run` is in with slope a21: the pendulum whose g / l
// it is nearest (core/pendulum/pendulum_run.h SlopeCondition) and the side
// (a21 < 0: the stable bottom; > 0: the top).
std::string RegimeName(const RunInfo& run, double a21) {
  pendulum::PendulumOptions o;
  o.g = run.g;
  o.l = run.l;
  o.l2 = run.l2;
  return absl::StrCat(ConditionName(run, pendulum::SlopeCondition(a21, o)),
                      a21 > 0 ? " top" : " bottom");
}

// The four regimes in fixed colours.
std::string RegimeScale(const RunInfo& run) {
  JsonWriter w;
  w.BeginObject().Key("domain").BeginArray();
  for (int c = 0; c < 2; ++c) {
    for (const char* side : {" bottom", " top"})
      w.String(absl::StrCat(ConditionName(run, c), side));
  }
  w.EndArray().Key("range").BeginArray();
  for (const char* colour : {"#1f77b4", "#9ecae1", "#d62728", "#fc9272"}) w.String(colour);
  w.EndArray().EndObject();
  return w.Take();
}

// (a) a21 of every module of (at most kMaxSeedLines) runs.
void RenderA21(const ReportData& data, const Group& group, const std::string& rule_json,
               Page* page) {
  JsonWriter a21;
  a21.BeginArray();
  int points = 0;
  for (size_t k = 0; k < group.runs.size() && static_cast<int>(k) < kMaxSeedLines; ++k) {
    const RunInfo& run = data.runs[group.runs[k]];
    const RunAggregate& agg = data.aggregates[group.runs[k]];
    for (size_t m = 0; m < agg.a21.size(); ++m) {
      double last = NAN;
      for (double v : agg.a21[m]) last = std::isnan(v) ? last : v;
      if (std::isnan(last)) continue;
      const std::string regime = RegimeName(run, last);
      for (size_t t = 0; t < agg.a21[m].size(); ++t) {
        if (std::isnan(agg.a21[m][t])) continue;
        a21.BeginObject().Key("regime").String(regime);
        a21.Key("run").String(absl::StrCat(run.run_id, "/", m + 1));
        a21.Key("trial").Int(static_cast<long long>(t) + 1);
        a21.Key("a21").Number(agg.a21[m][t], 4).EndObject();
        ++points;
      }
    }
  }
  a21.EndArray();
  if (points == 0) return;
  const RunInfo& r0 = data.runs[group.runs.front()];
  JsonWriter slopes;
  slopes.BeginArray();
  for (int c = 0; c < 2; ++c) {
    const double g_over_l = r0.g / (c == 0 ? r0.l : r0.l2);
    for (double sign : {-1.0, 1.0}) {
      slopes.BeginObject().Key("y").Number(sign * g_over_l, 4);
      slopes.Key("label").String(absl::StrFormat("true slope %s%s: %+.3g", ConditionName(r0, c),
                                                 sign > 0 ? " top" : " bottom", sign * g_over_l));
      slopes.EndObject();
    }
  }
  slopes.EndArray();
  page->Chart(Fill(kA21Spec, {{"TITLE", JsonString("(a) a21 of every module and run")},
                              {"DATA", a21.Take()},
                              {"SLOPES", slopes.Take()},
                              {"REGIMES", RegimeScale(r0)},
                              {"RULES", rule_json}}));
}

// The two pendulums in two fixed colours (the agent palette would grey them).
std::string ConditionScale(const RunInfo& r0) {
  JsonWriter conditions;
  conditions.BeginObject().Key("domain").BeginArray().String(ConditionName(r0, 0));
  conditions.String(ConditionName(r0, 1)).EndArray();
  conditions.Key("range").BeginArray().String("#1f77b4").String("#d62728").EndArray().EndObject();
  return conditions.Take();
}

// (f) the handover delay and (g) the false switches per trial after the
// switch, means over the group's runs, one series per pendulum.
void RenderInTime(const ReportData& data, const Group& group, const std::string& rule_json,
                  Page* page) {
  const RunInfo& r0 = data.runs[group.runs.front()];
  struct Metric {
    std::vector<double> RunAggregate::*series;
    const char* title;
    const char* y;
  };
  const Metric metrics[] = {
      {&RunAggregate::handover_delay, "(f) handover delay after each switch",
       "s until the pendulum's modules hold > 0.5"},
      {&RunAggregate::false_switches, "(g) false switches per trial",
       "majority lost without a change of pendulum"},
  };
  for (const Metric& metric : metrics) {
    const size_t T = static_cast<size_t>(std::max(0, group.trials));
    std::vector<double> sum(T, 0.0);
    std::vector<int> n(T, 0), condition(T, 0);
    for (int r : group.runs) {
      const RunAggregate& agg = data.aggregates[r];
      const std::vector<double>& v = agg.*metric.series;
      for (size_t t = static_cast<size_t>(r0.switch_trial); t < v.size() && t < T; ++t) {
        if (std::isnan(v[t])) continue;
        sum[t] += v[t];
        ++n[t];
        condition[t] = t < agg.trial_condition.size() ? agg.trial_condition[t] : 0;
      }
    }
    JsonWriter w;
    w.BeginArray();
    int points = 0;
    for (size_t t = 0; t < T; ++t) {
      if (n[t] == 0) continue;
      w.BeginObject().Key("condition").String(ConditionName(r0, condition[t]));
      w.Key("trial").Int(static_cast<long long>(t) + 1).Key("v").Number(sum[t] / n[t], 4);
      w.Key("n").Int(n[t]).EndObject();
      ++points;
    }
    w.EndArray();
    if (points == 0) continue;
    page->Chart(Fill(kInTimeSpec, {{"TITLE", JsonString(metric.title)},
                                   {"YTITLE", JsonString(metric.y)},
                                   {"DATA", w.Take()},
                                   {"CONDS", ConditionScale(r0)},
                                   {"RULES", rule_json}}));
  }
}

// (b) the average reward per trial, one series per condition: a thin line per
// run and the mean; the optimum of each condition dash-dotted.
void RenderAverageReward(const ReportData& data, const Group& group, const std::string& rule_json,
                         Page* page) {
  JsonWriter avg;
  avg.BeginArray();
  const int T = group.trials;
  const RunInfo& r0 = data.runs[group.runs.front()];
  std::vector<double> sum(static_cast<size_t>(std::max(0, T)), 0.0);
  std::vector<int> n(sum.size(), 0), condition(sum.size(), 0);
  for (size_t k = 0; k < group.runs.size(); ++k) {
    const RunInfo& run = data.runs[group.runs[k]];
    const RunAggregate& agg = data.aggregates[group.runs[k]];
    for (size_t t = 0; t < agg.trial_reward.size() && t < sum.size(); ++t) {
      if (std::isnan(agg.trial_reward[t]) || agg.trial_steps[t] <= 0) continue;
      const double v = agg.trial_reward[t] / (agg.trial_steps[t] * run.dt);
      const int c = t < agg.trial_condition.size() ? agg.trial_condition[t] : 0;
      sum[t] += v;
      ++n[t];
      condition[t] = c;  // the schedule is the same for every run of a group
      if (static_cast<int>(k) >= kMaxSeedLines) continue;
      avg.BeginObject().Key("kind").String("seed").Key("condition").String(ConditionName(run, c));
      avg.Key("line").String(absl::StrCat(run.run_id, "/", c));
      avg.Key("trial").Int(static_cast<long long>(t) + 1).Key("v").Number(v, 4).EndObject();
    }
  }
  for (size_t t = 0; t < sum.size(); ++t) {
    if (n[t] == 0) continue;
    avg.BeginObject().Key("kind").String("mean");
    avg.Key("condition").String(ConditionName(r0, condition[t]));
    avg.Key("trial").Int(static_cast<long long>(t) + 1).Key("v").Number(sum[t] / n[t], 4);
    avg.EndObject();
  }
  avg.EndArray();
  JsonWriter opt;
  opt.BeginArray();
  for (int c = 0; c < 2; ++c) {
    const std::optional<TaskOptimum> o = PendulumOptimumOf(data, group.runs.front(), c);
    if (!o || o->trial_time <= 0) continue;
    const double v = o->result.j / o->trial_time;
    opt.BeginObject().Key("condition").String(ConditionName(r0, c)).Key("v").Number(v, 5);
    opt.Key("label").String(absl::StrFormat("optimum %s: average reward %.3f (J %.2f)",
                                            ConditionName(r0, c), v, o->result.j));
    opt.EndObject();
  }
  opt.EndArray();
  page->Chart(Fill(kAvgRewardSpec, {{"TITLE", JsonString("(b) average reward per trial")},
                                    {"DATA", avg.Take()},
                                    {"CONDS", ConditionScale(r0)},
                                    {"OPT", opt.Take()},
                                    {"RULES", rule_json}}));
}

// The Figure 8 group and the oracle baselines of its task.
std::vector<int> Figure8Yardsticks(const ReportData& data, int f8) {
  std::vector<int> groups = {f8};
  for (int g : SameTaskGroups(data, f8, {"mlqc-oracle", "mlqc-exact"})) groups.push_back(g);
  return groups;
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add("<section id=\"fig8\"><h2>Figure 8: non-stationary pendulum</h2>\n");
  const int f8 = PickFigure8Group(data);
  page->FigureStart(
      "When the pendulum alternates between two lengths, the modules split between them: a21 of "
      "every module settles near the true slopes of its regime (-9.8/+9.8 short, -0.98/+0.98 "
      "long), and the average reward recovers.",
      Note(data, f8));
  if (f8 >= 0) {
    const Group& group = data.groups[f8];
    const int sw = data.runs[group.runs.front()].switch_trial;
    JsonWriter rules;
    rules.BeginArray();
    rules.BeginObject().Key("x").Number(sw + 0.5, 3).Key("label").String("alternating").EndObject();
    rules.EndArray();
    const std::string rule_json = rules.Take();
    Prefetch(data, f8);
    RenderA21(data, group, rule_json, page);
    RenderAverageReward(data, group, rule_json, page);
    RenderSections(data, {f8}, /*reward=*/false, page);
    RenderInTime(data, group, rule_json, page);
    RenderYardsticks(data, Figure8Yardsticks(data, f8), page);
  }
  page->FigureEnd();
  page->Add("</section>\n");
}
}  // namespace

std::vector<std::pair<int, int>> Figure8OptimumRuns(const ReportData& data) {
  return OptimumRuns(data, PickFigure8Group(data));
}

const Section kFigure8Section = {"fig8", AppendClaims, Render};

}  // namespace mmrl::dashboard
