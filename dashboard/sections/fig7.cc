// Figure 7: J = integral of r dt per trial, one thin line per seed and the
// mean, for MLQC(2/4/8) and the actor-critic (the sweep figure7 first), and
// the actor-critic's longest study; the scorecard rows of SPEC 8's Fig. 7
// (learning trial L per seed, learned k/n, median L, retention; the floor and
// goal tiers under B1, and under the revised reading b2 when the store has it).
#include "dashboard/sections/fig7.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "dashboard/html.h"
#include "dashboard/pendulum_optimum.h"
#include "dashboard/section.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {
namespace {

// Appends the task's optimum for group g's environment to a measured row.
void AppendOptimum(const ReportData& data, int g, ClaimResult* c) {
  if (g < 0 || c->measured.empty() || data.groups[g].runs.empty()) return;
  const std::string context = OptimumContext(data, data.groups[g].runs.front(), 0);
  if (!context.empty()) absl::StrAppend(&c->measured, "; ", context);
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

bool Mlqc2GoalHolds(const LearningSummary& ls) {
  return ls.n > 0 && ls.learned >= 0.8 * ls.n && ls.median_learned <= 40 && ls.retention.n > 0 &&
         ls.retention.mean >= 0.8;
}

namespace {

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

// "retention m [lo, hi] over trials a-b (per learned seed: ...)" (SPEC 5.8, 8).
std::string RetentionText(const LearningSummary& ls) {
  std::string ret_seeds;
  for (double f : ls.retention_per_seed)
    absl::StrAppend(&ret_seeds, ret_seeds.empty() ? "" : ", ", Fmt(f, 1));
  return ls.retention.n == 0
             ? "retention n/a (no learned seed)"
             : absl::StrFormat("retention %s over trials %d-%d (per learned seed: %s)",
                               FormatMeanInterval(ls.retention, 2), ls.retention_first,
                               ls.retention_last, ret_seeds);
}

// SPEC 8's "MLQC(2) fastest": median L (all seeds) of n = 2 below those of
// n = 4 and 8. A tie is not "fastest" (under b2 all three medians are 2).
void ScoreFastest(const ReportData& data, const int (&groups)[3], ClaimResult* c) {
  if (groups[0] < 0 || groups[1] < 0 || groups[2] < 0 || !data.has_t_up) return;
  double med[3];
  for (int k = 0; k < 3; ++k) med[k] = SummariseLearning(data, groups[k], 100).median_all;
  c->measured =
      absl::StrFormat("median L: n=2 %s, n=4 %s, n=8 %s%s", Fmt(med[0], 1), Fmt(med[1], 1),
                      Fmt(med[2], 1), med[0] == med[1] || med[0] == med[2] ? " (n=2 ties)" : "");
  c->verdict = med[0] < med[1] && med[0] < med[2] ? Verdict::kHeld : Verdict::kNotHeld;
}

// The learning summary of a group and its L per seed as text.
std::pair<LearningSummary, std::string> LText(const ReportData& data, int g) {
  const LearningSummary ls = SummariseLearning(data, g, kLearnedWithinTrials);
  std::string per_seed;
  for (double L : ls.per_seed) absl::StrAppend(&per_seed, per_seed.empty() ? "" : ", ", Fmt(L, 0));
  return std::make_pair(ls, per_seed);
}

// MLQC(n) learns within 100 trials (floor); for n = 2 also its goal tier.
void AppendLearnsClaims(const ReportData& data, const Figure7Groups& f7, int k,
                        std::vector<ClaimResult>* out) {
  const int n = kFigure7Modules[k];
  ClaimResult c{"Fig. 7",
                absl::StrFormat("MLQC(%d) learns the swing-up from random models within 100 "
                                "trials.",
                                n),
                n == 2 ? ">= 5/10 seeds with L <= 100, median L of learned seeds <= 40 and "
                         "retention >= 0.5 (floor)"
                       : ">= 8/10 seeds with L <= 100 (floor)",
                "", Verdict::kNotRun};
  // MLQC(2)'s goal (SPEC 8): >= 8/10, median L <= 40, retention >= 0.8.
  ClaimResult goal{"Fig. 7", "MLQC(2) learns reliably and keeps the swing-up (the paper's claim).",
                   "goal: >= 8/10 seeds with L <= 100, median L of learned seeds <= 40 and "
                   "retention >= 0.8 (retention: mean over learned seeds of the fraction of "
                   "trials 91-100 with upright_time >= 10 s)",
                   "", Verdict::kNotRun};
  if (n == 2) {
    c.keys = {"figure7/mlqc2-learns-floor", "figure7/mlqc2-median-L",
              "figure7/mlqc2-retention-floor"};
    goal.keys = {"figure7/mlqc2-learns-goal", "figure7/mlqc2-retention-goal"};
  } else {
    c.keys = {absl::StrFormat("figure7/mlqc%d-learns", n)};
  }
  const int g = f7.mlqc[k];
  if (g >= 0 && !data.has_t_up) {
    c.measured = goal.measured = kNoUprightText;
    c.verdict = goal.verdict = Verdict::kNotMeasurable;
  } else if (g >= 0) {
    const auto [ls, per_seed] = LText(data, g);
    c.measured = absl::StrFormat(
        "%d/%d learned (Wilson 95%% [%s, %s]); median L of learned seeds %s; L per seed: %s "
        "[%s]",
        ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2), Fmt(ls.learned_ci.hi, 2),
        Fmt(ls.median_learned, 1), per_seed, GroupLabel(data, g));
    const bool rate = n == 2 ? ls.learned >= 0.5 * ls.n : ls.learned >= 0.8 * ls.n;
    if (n == 2) {
      const std::string ret = RetentionText(ls);
      absl::StrAppend(&c.measured, "; ", ret);
      const bool ret_floor = ls.retention.n > 0 && ls.retention.mean >= 0.5;
      c.verdict = HeldIf(ls.n > 0 && rate && ls.median_learned <= 40 && ret_floor);
      goal.measured = absl::StrFormat("%d/%d learned; median L %s; %s", ls.learned, ls.n,
                                      Fmt(ls.median_learned, 1), ret);
      goal.verdict = HeldIf(Mlqc2GoalHolds(ls));
    } else {
      c.verdict = HeldIf(ls.n > 0 && rate);
    }
  }
  AppendOptimum(data, g, &c);
  AppendOptimum(data, g, &goal);
  out->push_back(c);
  if (n == 2) out->push_back(goal);
}

// The revised reading b2 (core/pendulum/mlqc.h: B1 with RLS-with-forgetting
// dynamics, SPEC 5.2, and tau_p = 0.05 s, SPEC 5.5 [A]), when the store has
// it: SPEC 8's MLQC(2) goal tier and "MLQC(2) fastest", beside B1's rows.
void AppendB2Claims(const ReportData& data, const Figure7Groups& f7,
                    std::vector<ClaimResult>* out) {
  if (f7.b2[0] < 0 && f7.b2[1] < 0 && f7.b2[2] < 0) return;
  ClaimResult goal{"Fig. 7",
                   "Revised reading b2: MLQC(2) learns reliably and keeps the swing-up (the "
                   "paper's claim).",
                   "goal: >= 8/10 seeds with L <= 100, median L of learned seeds <= 40 and "
                   "retention >= 0.8, under the preset b2 (B1 + RLS-with-forgetting dynamics + "
                   "tau_p = 0.05 s)",
                   "", Verdict::kNotRun};
  goal.keys = {"figure7-b2/b2-mlqc2-learns", "figure7-b2/b2-mlqc2-median-L",
               "figure7-b2/b2-mlqc2-retention"};
  const int g = f7.b2[0];
  if (g >= 0 && !data.has_t_up) {
    goal.measured = kNoUprightText;
    goal.verdict = Verdict::kNotMeasurable;
  } else if (g >= 0) {
    const auto [ls, per_seed] = LText(data, g);
    goal.measured = absl::StrFormat(
        "%d/%d learned (Wilson 95%% [%s, %s]); median L %s; L per "
        "seed: %s; %s [%s]",
        ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2), Fmt(ls.learned_ci.hi, 2),
        Fmt(ls.median_learned, 1), per_seed, RetentionText(ls), GroupLabel(data, g));
    goal.verdict = HeldIf(Mlqc2GoalHolds(ls));
  }
  AppendOptimum(data, g, &goal);
  out->push_back(goal);
  ClaimResult fast{"Fig. 7", "Revised reading b2: MLQC(2) learns fastest of n = 2, 4, 8.",
                   "goal: median L (all seeds, never = inf) of n = 2 < those of n = 4 and 8, "
                   "under the preset b2",
                   "", Verdict::kNotRun};
  fast.keys = {"figure7-b2/b2-mlqc2-fastest-vs-4", "figure7-b2/b2-mlqc2-fastest-vs-8"};
  ScoreFastest(data, f7.b2, &fast);
  out->push_back(fast);
}

// The actor-critic is much slower (floor), and every MLQC(n) faster (goal).
void AppendActorCriticClaims(const ReportData& data, const Figure7Groups& f7,
                             std::vector<ClaimResult>* out) {
  const int lg = f7.ac_long >= 0 ? f7.ac_long : f7.ac;
  {
    ClaimResult c{"Fig. 7", "The non-modular actor-critic is much slower than MLQC.",
                  "actor-critic learns in <= 2/10 seeds within 100 trials (floor); its L over the "
                  "longest study reported",
                  "", Verdict::kNotRun};
    c.keys = {"figure7/ac-slow"};
    if (f7.ac >= 0 && !data.has_t_up) {
      c.measured = kNoUprightText;
      c.verdict = Verdict::kNotMeasurable;
    } else if (f7.ac >= 0) {
      const LearningSummary ls = SummariseLearning(data, f7.ac, kLearnedWithinTrials);
      c.measured = absl::StrFormat("%d/%d learned within 100 trials (Wilson 95%% [%s, %s]) [%s]",
                                   ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2),
                                   Fmt(ls.learned_ci.hi, 2), GroupLabel(data, f7.ac));
      const auto [longs, per_seed] = LText(data, lg);
      c.measured += absl::StrFormat("; over %d trials: L per seed %s, median %s",
                                    data.groups[lg].trials, per_seed, Fmt(longs.median_all, 1));
      c.verdict = HeldIf(ls.n > 0 && ls.learned <= 0.2 * ls.n);
    }
    AppendOptimum(data, f7.ac, &c);
    out->push_back(c);
  }
  ClaimResult c{"Fig. 7", "Every MLQC(n) learns faster than the actor-critic.",
                "goal: median L of each MLQC(n) < median L of the actor-critic (longest study)", "",
                Verdict::kNotRun};
  c.keys = {"figure7/mlqc2-faster-than-ac", "figure7/mlqc4-faster-than-ac",
            "figure7/mlqc8-faster-than-ac"};
  int present = 0, faster = 0;
  std::string text;
  if (lg >= 0 && data.has_t_up) {
    const double ac_med = SummariseLearning(data, lg, 100).median_all;
    for (int k = 0; k < 3; ++k) {
      if (f7.mlqc[k] < 0) continue;
      ++present;
      const double med = SummariseLearning(data, f7.mlqc[k], 100).median_all;
      faster += (med < ac_med) ? 1 : 0;
      absl::StrAppend(&text, text.empty() ? "" : ", ", "MLQC(", kFigure7Modules[k], ") ",
                      Fmt(med, 1));
    }
    if (present > 0) {
      c.measured = absl::StrFormat("median L: %s; actor-critic %s (%d trials)", text,
                                   Fmt(ac_med, 1), data.groups[lg].trials);
      c.verdict = HeldIf(faster == present);
    }
  }
  out->push_back(c);
}

std::vector<std::pair<int, int>> OptimumRuns(const ReportData& data, const Figure7Groups& f7) {
  std::vector<std::pair<int, int>> runs;
  for (int g : {f7.mlqc[0], f7.mlqc[1], f7.mlqc[2], f7.ac, f7.ac_long, f7.b2[0]}) {
    if (g >= 0 && !data.groups[g].runs.empty()) runs.emplace_back(data.groups[g].runs.front(), 0);
  }
  return runs;
}

// The groups' optima, solved in parallel before anything waits for one.
void Prefetch(const ReportData& data, const Figure7Groups& f7) {
  PrefetchPendulumOptima(data, OptimumRuns(data, f7));
}

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                  std::vector<ClaimResult>* out) {
  const Figure7Groups f7 = PickFigure7Groups(data);
  Prefetch(data, f7);
  for (int k = 0; k < 3; ++k) AppendLearnsClaims(data, f7, k, out);
  ClaimResult c{"Fig. 7", "MLQC(2) learns fastest of n = 2, 4, 8.",
                "goal: median L (all seeds, never = inf) of n = 2 < those of n = 4 and 8", "",
                Verdict::kNotRun};
  c.keys = {"figure7/mlqc2-fastest-vs-4", "figure7/mlqc2-fastest-vs-8"};
  ScoreFastest(data, f7.mlqc, &c);
  out->push_back(c);
  AppendB2Claims(data, f7, out);
  AppendActorCriticClaims(data, f7, out);
}

constexpr char kCurvesSpec[] = R"vl("width":620,"height":300,"title":@TITLE@,
"data":{"values":@DATA@},
"layer":[
 {"transform":[{"filter":"datum.kind == 'seed'"}],
  "mark":{"type":"line","strokeWidth":0.8,"opacity":0.35},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"v","type":"quantitative","title":@YTITLE@},
   "color":{"field":"agent","type":"nominal","title":"agent","sort":null,"scale":@COLOURS@},
   "detail":{"field":"run","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],
  "mark":{"type":"line","strokeWidth":2.5},
  "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"agent","type":"nominal","sort":null,"scale":@COLOURS@},
   "detail":{"field":"series","type":"nominal"},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"v","type":"quantitative","format":".3f"}]}},
 {"transform":[{"filter":"datum.kind == 'L'"}],
  "mark":{"type":"point","shape":"triangle-down","filled":true,"size":70,"opacity":0.9},
  "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"agent","type":"nominal","sort":null,"scale":@COLOURS@},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"seed","type":"quantitative"},
    {"field":"trial","type":"quantitative","title":"L"},{"field":"v","type":"quantitative","format":".3f","title":"J_L"}]}},
 {"data":{"values":@OPT@},"mark":{"type":"rule","strokeDash":[8,3,2,3],"color":"black"},
  "encoding":{"y":{"field":"optimum","type":"quantitative"},
   "tooltip":[{"field":"label","type":"nominal"},{"field":"optimum","type":"quantitative","format":".3f"}]}}
])vl";

// The optimum of each distinct environment of `groups` (dash-dotted rules),
// and their labels for the note.
std::string OptimumRows(const ReportData& data, const std::vector<int>& groups,
                        std::vector<std::string>* labels) {
  JsonWriter rows;
  rows.BeginArray();
  std::set<std::string> seen;
  for (int g : groups) {
    const RunInfo& run = data.runs[data.groups[g].runs.front()];
    const std::optional<TaskOptimum> o = PendulumOptimumOf(data, data.groups[g].runs.front(), 0);
    if (!o) continue;
    const std::string label = absl::StrFormat("optimum J %.2f (R = %g, %g-s trials)", o->result.j,
                                              run.control_cost, o->trial_time);
    if (!seen.insert(label).second) continue;
    labels->push_back(label);
    rows.BeginObject().Key("optimum").Number(o->result.j, 6).Key("label").String(label).EndObject();
  }
  rows.EndArray();
  return rows.Take();
}

std::string CurveColours(const ReportData& data, const std::vector<int>& groups) {
  std::vector<std::string> keys;
  for (int g : groups) {
    if (!data.groups[g].runs.empty()) keys.push_back(AgentKey(data, g));
  }
  return ColourScale(keys);
}

// Reward-per-trial curves (one thin line per seed, the mean bold) of `groups`.
std::string CurveRows(const ReportData& data, const std::vector<int>& groups) {
  JsonWriter rows;
  rows.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    if (group.runs.empty()) continue;
    const std::string series = ShortGroupName(data, g);
    const std::string key = AgentKey(data, g);
    const int bin = data.aggregates[group.runs.front()].bin;
    const size_t bins = data.aggregates[group.runs.front()].bin_reward.size();
    for (size_t k = 0; k < group.runs.size(); ++k) {
      if (static_cast<int>(k) >= kMaxSeedLines) break;
      const RunAggregate& a = data.aggregates[group.runs[k]];
      for (size_t b = 0; b < a.bin_reward.size(); ++b) {
        rows.BeginObject().Key("kind").String("seed").Key("series").String(series);
        rows.Key("agent").String(key);
        rows.Key("run").Int(data.runs[group.runs[k]].run_id);
        rows.Key("trial").Int(static_cast<long long>(b) * a.bin + 1);
        rows.Key("v").Number(a.bin_reward[b], 4).EndObject();
      }
    }
    for (size_t b = 0; b < bins; ++b) {
      double sum = 0;
      int n = 0;
      for (int r : group.runs) {
        const RunAggregate& a = data.aggregates[r];
        if (b < a.bin_reward.size() && !std::isnan(a.bin_reward[b])) {
          sum += a.bin_reward[b];
          ++n;
        }
      }
      rows.BeginObject().Key("kind").String("mean").Key("series").String(series);
      rows.Key("agent").String(key);
      rows.Key("trial").Int(static_cast<long long>(b) * bin + 1);
      rows.Key("v").Number(n > 0 ? sum / n : std::nan(""), 4).EndObject();
    }
    // Each seed's learning trial L (SPEC 8), marked on its own J_L.
    for (int r : group.runs) {
      const RunAggregate& a = data.aggregates[r];
      const double L = a.trials_to_criterion;
      if (!std::isfinite(L) || L < 1 || L > static_cast<double>(a.trial_reward.size())) continue;
      rows.BeginObject().Key("kind").String("L").Key("series").String(series);
      rows.Key("agent").String(key).Key("run").Int(data.runs[r].run_id);
      rows.Key("seed").Int(data.runs[r].seed).Key("trial").Int(static_cast<long long>(L));
      rows.Key("v").Number(a.trial_reward[static_cast<size_t>(L) - 1], 4).EndObject();
    }
  }
  rows.EndArray();
  return rows.Take();
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add("<section id=\"fig7\"><h2>Figure 7: cumulative reward per trial</h2>\n");
  const Figure7Groups f7 = PickFigure7Groups(data);
  std::vector<int> short_groups, long_groups;
  for (int g : {f7.mlqc[0], f7.mlqc[1], f7.mlqc[2], f7.ac}) {
    if (g >= 0) short_groups.push_back(g);
  }
  if (f7.ac_long >= 0 && f7.ac_long != f7.ac) long_groups.push_back(f7.ac_long);
  Prefetch(data, f7);
  std::vector<std::string> labels;
  const std::string short_opt = OptimumRows(data, short_groups, &labels);
  const std::string long_opt = OptimumRows(data, long_groups, &labels);
  std::sort(labels.begin(), labels.end());
  labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
  std::string optimum_note;
  if (!labels.empty()) {
    optimum_note = absl::StrCat(
        " Dash-dotted: the task's optimum of J (", absl::StrJoin(labels, "; "),
        "), by dynamic programming on a ", data.optimum_nodes,
        "-node grid per axis, J of its policy simulated in the task's integrator "
        "(core/pendulum/optimum.h; `mmrl optimum --experiment pendulum` refines it until it "
        "changes < 1%).");
  }
  page->FigureStart(
      "MLQC with 2, 4 or 8 modules learns the swing-up within tens of trials; the non-modular "
      "actor-critic is much slower. One thin line per seed, the mean in bold.",
      !HasPendulum(data) ? std::string(kNoPendulumText)
      : short_groups.empty()
          ? "<b>not run</b>: no stationary MLQC or actor-critic pendulum group."
          : absl::StrCat("J_k = integral of r dt over trial k (trials.reward) of the groups the "
                         "scorecard uses (the sweep figure7 first, then most seeds); averaged in "
                         "bins of up to ",
                         kMaxBinsPerRun, " per run; at most ", kMaxSeedLines,
                         " seed lines per group. Triangles: each seed's learning trial L (the "
                         "first of 3 consecutive trials with upright_time >= 10 s), on its J.",
                         H(optimum_note)));
  if (!short_groups.empty()) {
    page->Chart(Fill(kCurvesSpec, {{"TITLE", JsonString("MLQC(2, 4, 8) and the actor-critic")},
                                   {"YTITLE", JsonString("J = integral of r dt per trial")},
                                   {"COLOURS", CurveColours(data, short_groups)},
                                   {"DATA", CurveRows(data, short_groups)},
                                   {"OPT", short_opt}}));
  }
  if (!long_groups.empty()) {
    page->Chart(Fill(kCurvesSpec, {{"TITLE", JsonString("actor-critic, longest study")},
                                   {"YTITLE", JsonString("J = integral of r dt per trial")},
                                   {"COLOURS", CurveColours(data, long_groups)},
                                   {"DATA", CurveRows(data, long_groups)},
                                   {"OPT", long_opt}}));
  }
  if (!short_groups.empty()) {  // beside the oracle with exact models, and the optimum
    std::vector<int> yardsticks = short_groups;
    for (int g : SameTaskGroups(data, short_groups.front(), {"mlqc-exact", "mlqc-oracle"})) {
      yardsticks.push_back(g);
    }
    RenderYardsticks(data, yardsticks, page);
  }
  page->FigureEnd();
  page->Add("</section>\n");
}

}  // namespace

std::vector<std::pair<int, int>> Figure7OptimumRuns(const ReportData& data) {
  return OptimumRuns(data, PickFigure7Groups(data));
}

const Section kFigure7Section = {"fig7", AppendClaims, Render};

}  // namespace mmrl::dashboard
