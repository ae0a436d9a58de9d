// The pendulum rows of the scorecard (Figures 4-8; SPEC 8's floor and goal
// tiers), every verdict computed from the measures of pendulum_analysis.h.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/pendulum_analysis.h"

namespace mmrl::dashboard {
namespace {

constexpr char kNoUprightText[] = "pendulum runs exist, but the store has no upright_time column";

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

// SPEC 8's goal tier for MLQC(2): >= 8/10 learned, median L <= 40, retention >= 0.8.
bool Mlqc2GoalHolds(const LearningSummary& ls) {
  return ls.n > 0 && ls.learned >= 0.8 * ls.n && ls.median_learned <= 40 && ls.retention.n > 0 &&
         ls.retention.mean >= 0.8;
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

}  // namespace

void AppendPendulumClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                          std::vector<ClaimResult>* claims) {
  std::vector<ClaimResult>& out = *claims;
  auto verdict = [](bool ok) { return ok ? Verdict::kHeld : Verdict::kNotHeld; };
  // Pendulum (Figures 4-8).
  bool any_pendulum = false;
  for (const Group& g : data.groups) any_pendulum |= g.experiment != "hunting";
  {
    ClaimResult p{"Fig. 4",
                  "A trained 2-module MLQC swings up with a handover of responsibility from the "
                  "bottom to the top module.",
                  "see SPEC 6 (no band in SPEC 8)", "", Verdict::kNotRun};
    if (any_pendulum) {
      p.measured = "pendulum data present: drawn below, not scored (SPEC 8 sets no band)";
      p.verdict = Verdict::kNotMeasurable;
    }
    out.push_back(p);
  }
  // Figures 5 and 6 (SPEC 8, Fig. 5): the learned models of every learned seed.
  const Figure56Groups f56 = PickFigure56Groups(data);
  // SPEC 8, Fig. 5: "with exact initial models plus learning, this holds in
  // >= 6/10 seeds": the same check on every seed (learned or not) of the
  // MLQC(2) group with exact_init, at its latest snapshot.
  ClaimResult exact{"Fig. 5",
                    "From exact initial models plus learning, the Fig. 5 decomposition holds.",
                    "the Fig. 5 check (as above) in >= 6/10 seeds, every seed counted, of MLQC(2) "
                    "started from SPEC 5.7's exact local models (exact_init) (SPEC 8)",
                    "", Verdict::kNotRun};
  if (f56.exact >= 0) {
    const Figure56Check check = CheckFigure56(data, f56.exact);
    const int n = static_cast<int>(check.seeds.size());
    std::string failures;
    for (const Figure56Seed& s : check.seeds) {
      if (!s.ok) absl::StrAppend(&failures, "; seed ", s.seed, ": ", s.why);
    }
    const Interval ci = WilsonInterval(check.all_ok, n);
    std::string ranges;
    if (check.learned_ok > 0) {
      const auto r = [](const Figure56Check::Range& x) {
        return absl::StrFormat("[%+.2f, %+.2f]", x.lo, x.hi);
      };
      ranges = absl::StrFormat("; over the learned seeds that hold, bottom a21 %s, top a21 %s",
                               r(check.bottom_a21), r(check.top_a21));
    }
    exact.measured = absl::StrFormat(
        "%d/%d seeds hold (Wilson 95%% [%s, %s]); %d/%d learned (L <= 100)%s; snapshot after "
        "trial %d%s [%s]",
        check.all_ok, n, Fmt(ci.lo, 2), Fmt(ci.hi, 2), check.learned, n, ranges,
        n > 0 ? check.seeds.front().snapshot_trial : 0, failures, GroupLabel(data, f56.exact));
    exact.verdict = n == 0                    ? Verdict::kNotMeasurable
                    : check.all_ok >= 0.6 * n ? Verdict::kHeld
                                              : Verdict::kNotHeld;
  }
  for (const int n : {2, 8}) {
    const int g = n == 2 ? f56.fig5 : f56.fig6;
    ClaimResult c{
        n == 2 ? "Fig. 5" : "Fig. 6",
        n == 2 ? "With 2 modules, one learns the bottom (negative-feedback model, reward minimum, "
                 "destabilising controller) and the other the top (positive-feedback model, "
                 "reward peak near pi, stabilising LQR)."
               : "With 8 modules, modules still specialise in the bottom and the top (redundant "
                 "modules do not prevent the decomposition).",
        absl::StrCat(
            n == 2 ? "" : "SPEC 8's Fig. 5 band applied to n = 8 (SPEC 8 sets none for Fig. 6): ",
            "in every seed that learned (L <= 100), at its last snapshot, a bottom module (a21 in "
            "[-12, -4], Q_tt < 0, max Re eig(A - BK) > 0) and a top module (a21 in [4, 12], "
            "Q_tt > 0, reward peak within 0.5 rad of pi, max Re eig(A - BK) < 1/(2 tau))"),
        "", Verdict::kNotRun};
    if (g < 0) {
      out.push_back(c);
      if (n == 2) out.push_back(exact);
      continue;
    }
    const Figure56Check check = CheckFigure56(data, g);
    std::string failures;
    for (const Figure56Seed& s : check.seeds) {
      if (s.learned && !s.ok) absl::StrAppend(&failures, "; seed ", s.seed, ": ", s.why);
    }
    const int snap = check.seeds.empty() ? 0 : check.seeds.front().snapshot_trial;
    if (!data.has_t_up) {
      c.measured = kNoUprightText;
      c.verdict = Verdict::kNotMeasurable;
    } else if (check.learned == 0) {
      c.measured = absl::StrFormat("no seed learned (%d seeds with a snapshot) [%s]",
                                   check.seeds.size(), GroupLabel(data, g));
      c.verdict = Verdict::kNotMeasurable;
    } else {
      const Interval ci = WilsonInterval(check.learned_ok, check.learned);
      std::string ranges;
      if (check.learned_ok > 0) {
        const auto r = [](const Figure56Check::Range& x) {
          return absl::StrFormat("[%+.2f, %+.2f]", x.lo, x.hi);
        };
        ranges = absl::StrFormat(
            "; over them, bottom a21 %s, max Re %s; top a21 %s, max Re %s, peak off pi by "
            "%s rad",
            r(check.bottom_a21), r(check.bottom_cl), r(check.top_a21), r(check.top_cl),
            absl::StrFormat("[%.2f, %.2f]", check.top_peak_off.lo, check.top_peak_off.hi));
      }
      c.measured = absl::StrFormat(
          "%d/%d learned seeds hold (Wilson 95%% [%s, %s])%s; all seeds %d/%d; snapshot after "
          "trial %d%s [%s]",
          check.learned_ok, check.learned, Fmt(ci.lo, 2), Fmt(ci.hi, 2), ranges, check.all_ok,
          check.seeds.size(), snap, failures, GroupLabel(data, g));
      c.verdict = verdict(check.learned_ok == check.learned);
    }
    out.push_back(c);
    if (n == 2) out.push_back(exact);
  }

  // Figure 7 (SPEC 8): learning trial L per seed.
  const Figure7Groups f7 = PickFigure7Groups(data);
  const auto l_text = [&](int g) {
    const LearningSummary ls = SummariseLearning(data, g, kLearnedWithinTrials);
    std::string per_seed;
    for (double L : ls.per_seed)
      absl::StrAppend(&per_seed, per_seed.empty() ? "" : ", ", Fmt(L, 0));
    return std::make_pair(ls, per_seed);
  };
  for (int k = 0; k < 3; ++k) {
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
    ClaimResult goal{"Fig. 7",
                     "MLQC(2) learns reliably and keeps the swing-up (the paper's claim).",
                     "goal: >= 8/10 seeds with L <= 100, median L of learned seeds <= 40 and "
                     "retention >= 0.8 (retention: mean over learned seeds of the fraction of "
                     "trials 91-100 with upright_time >= 10 s)",
                     "", Verdict::kNotRun};
    const int g = f7.mlqc[k];
    if (g >= 0 && !data.has_t_up) {
      c.measured = goal.measured = kNoUprightText;
      c.verdict = goal.verdict = Verdict::kNotMeasurable;
    } else if (g >= 0) {
      const auto [ls, per_seed] = l_text(g);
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
        c.verdict = verdict(ls.n > 0 && rate && ls.median_learned <= 40 && ret_floor);
        goal.measured = absl::StrFormat("%d/%d learned; median L %s; %s", ls.learned, ls.n,
                                        Fmt(ls.median_learned, 1), ret);
        goal.verdict = verdict(Mlqc2GoalHolds(ls));
      } else {
        c.verdict = verdict(ls.n > 0 && rate);
      }
    }
    out.push_back(c);
    if (n == 2) out.push_back(goal);
  }
  {
    ClaimResult c{"Fig. 7", "MLQC(2) learns fastest of n = 2, 4, 8.",
                  "goal: median L (all seeds, never = inf) of n = 2 < those of n = 4 and 8", "",
                  Verdict::kNotRun};
    ScoreFastest(data, f7.mlqc, &c);
    out.push_back(c);
  }
  // The revised reading b2 (core/pendulum/mlqc.h: B1 with RLS-with-forgetting
  // dynamics, SPEC 5.2, and tau_p = 0.05 s, SPEC 5.5 [A]), when the store has
  // it: SPEC 8's MLQC(2) goal tier and "MLQC(2) fastest", beside B1's rows.
  if (f7.b2[0] >= 0 || f7.b2[1] >= 0 || f7.b2[2] >= 0) {
    ClaimResult goal{"Fig. 7",
                     "Revised reading b2: MLQC(2) learns reliably and keeps the swing-up (the "
                     "paper's claim).",
                     "goal: >= 8/10 seeds with L <= 100, median L of learned seeds <= 40 and "
                     "retention >= 0.8, under the preset b2 (B1 + RLS-with-forgetting dynamics + "
                     "tau_p = 0.05 s)",
                     "", Verdict::kNotRun};
    const int g = f7.b2[0];
    if (g >= 0 && !data.has_t_up) {
      goal.measured = kNoUprightText;
      goal.verdict = Verdict::kNotMeasurable;
    } else if (g >= 0) {
      const auto [ls, per_seed] = l_text(g);
      goal.measured = absl::StrFormat(
          "%d/%d learned (Wilson 95%% [%s, %s]); median L %s; L per "
          "seed: %s; %s [%s]",
          ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2), Fmt(ls.learned_ci.hi, 2),
          Fmt(ls.median_learned, 1), per_seed, RetentionText(ls), GroupLabel(data, g));
      goal.verdict = verdict(Mlqc2GoalHolds(ls));
    }
    out.push_back(goal);
    ClaimResult fast{"Fig. 7", "Revised reading b2: MLQC(2) learns fastest of n = 2, 4, 8.",
                     "goal: median L (all seeds, never = inf) of n = 2 < those of n = 4 and 8, "
                     "under the preset b2",
                     "", Verdict::kNotRun};
    ScoreFastest(data, f7.b2, &fast);
    out.push_back(fast);
  }
  {
    ClaimResult c{"Fig. 7", "The non-modular actor-critic is much slower than MLQC.",
                  "actor-critic learns in <= 2/10 seeds within 100 trials (floor); its L over the "
                  "longest study reported",
                  "", Verdict::kNotRun};
    if (f7.ac >= 0 && !data.has_t_up) {
      c.measured = kNoUprightText;
      c.verdict = Verdict::kNotMeasurable;
    } else if (f7.ac >= 0) {
      const LearningSummary ls = SummariseLearning(data, f7.ac, kLearnedWithinTrials);
      c.measured = absl::StrFormat("%d/%d learned within 100 trials (Wilson 95%% [%s, %s]) [%s]",
                                   ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2),
                                   Fmt(ls.learned_ci.hi, 2), GroupLabel(data, f7.ac));
      const int lg = f7.ac_long >= 0 ? f7.ac_long : f7.ac;
      const auto [longs, per_seed] = l_text(lg);
      c.measured += absl::StrFormat("; over %d trials: L per seed %s, median %s",
                                    data.groups[lg].trials, per_seed, Fmt(longs.median_all, 1));
      c.verdict = verdict(ls.n > 0 && ls.learned <= 0.2 * ls.n);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 7", "Every MLQC(n) learns faster than the actor-critic.",
                  "goal: median L of each MLQC(n) < median L of the actor-critic (longest study)",
                  "", Verdict::kNotRun};
    const int lg = f7.ac_long >= 0 ? f7.ac_long : f7.ac;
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
        c.verdict = verdict(faster == present);
      }
    }
    out.push_back(c);
  }

  // Figure 8 (SPEC 8 floor): the split at the switch trial.
  const int f8 = PickFigure8Group(data);
  const Figure8Split split = f8 >= 0 ? MeasureFigure8(data, f8) : Figure8Split();
  {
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
        c.verdict = verdict(split.both_sides >= 0.9 * split.n);
        d.verdict = verdict(split.two_two >= 0.4 * split.n);
      }
      if (split.reward.n == 0) {
        e.measured = "no run of the group has trials 41-50 on {1,1}";
        e.verdict = Verdict::kNotMeasurable;
      } else {
        e.measured = absl::StrFormat("%s [%s, %s] (n=%d; trials %d-%d)", Fmt(split.reward.mean, 3),
                                     Fmt(split.reward.lo, 3), Fmt(split.reward.hi, 3),
                                     split.reward.n, split.reward_first, split.reward_last);
        e.verdict = verdict(split.reward.mean >= 0.2);
      }
    }
    out.push_back(c);
    out.push_back(d);
    out.push_back(e);
  }
  {
    ClaimResult b{"Fig. 8", "A learned torque gain b does not collapse in the stationary phase.",
                  absl::StrFormat("floor: >= 9/10 runs whose largest module b at the switch trial "
                                  "is >= %.1f (b floor 0.02, true b 1; [A] the reading of "
                                  "tests/experiments/pendulum_figures_test.cc)",
                                  kBNotCollapsed),
                  "", Verdict::kNotRun};
    ClaimResult two{"Fig. 8", "At the switch the 4 modules split 2+2 (the paper: six of ten runs).",
                    "goal: >= 6/10 runs with a 2+2 split at the switch trial", "",
                    Verdict::kNotRun};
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
            split.b_ok, split.b_n, Fmt(split.b_max_min, 3), Fmt(split.b_floor, 3),
            split.switch_trial, where);
        b.verdict = verdict(split.b_ok >= 0.9 * split.b_n);
      }
      if (split.n > 0) {
        const Interval ci = WilsonInterval(split.two_two, split.n);
        two.measured =
            absl::StrFormat("%d/%d runs (Wilson 95%% [%s, %s]) at trial %d%s", split.two_two,
                            split.n, Fmt(ci.lo, 2), Fmt(ci.hi, 2), split.switch_trial, where);
        two.verdict = verdict(split.two_two >= 0.6 * split.n);
      } else {
        two.measured = "no run has a21 of every module at the switch trial" + where;
        two.verdict = Verdict::kNotMeasurable;
      }
      const std::string window =
          absl::StrFormat(" (trials %d-%d)", split.late_first, split.last_trial);
      if (split.last_trial <= split.switch_trial) {
        cover.measured = keep.measured = up.measured = "the runs end at the switch" + where;
        cover.verdict = keep.verdict = up.verdict = Verdict::kNotMeasurable;
      } else {
        if (split.cover_n == 0) {
          cover.measured = "no run has a21 of every module at the last trial" + where;
          cover.verdict = Verdict::kNotMeasurable;
        } else {
          const Interval ci = WilsonInterval(split.covered, split.cover_n);
          cover.measured = absl::StrFormat(
              "%d/%d runs (Wilson 95%% [%s, %s]) at trial %d: %s%s", split.covered, split.cover_n,
              Fmt(ci.lo, 2), Fmt(ci.hi, 2), split.last_trial, split.cover_detail, where);
          cover.verdict = verdict(split.covered >= 0.8 * split.cover_n);
        }
        if (split.short_reward_late.n == 0) {
          keep.measured = "no {1,1} trial in the window" + window + where;
          keep.verdict = Verdict::kNotMeasurable;
        } else {
          keep.measured = absl::StrFormat(
              "average reward %s%s; fraction swung up (upright_time >= 10 s) %s; trials 41-50: "
              "%s%s",
              FormatMeanInterval(split.short_reward_late, 3), window,
              FormatMeanInterval(split.short_success_late, 2), Fmt(split.reward.mean, 3), where);
          keep.verdict = verdict(split.short_reward_late.mean >= 0.2);
        }
        if (split.long_success_late.n == 0) {
          up.measured = "no long trial with upright_time in the window" + window + where;
          up.verdict = Verdict::kNotMeasurable;
        } else {
          up.measured = absl::StrFormat(
              "fraction swung up %s%s; average reward on long trials %d-%d %s, on %d-%d %s, "
              "change %s%s",
              FormatMeanInterval(split.long_success_late, 2), window, split.switch_trial + 1,
              split.early_last, Fmt(split.long_reward_early.mean, 3), split.late_first,
              split.last_trial, Fmt(split.long_reward_late.mean, 3),
              FormatMeanInterval(split.long_reward_change, 3), where);
          up.verdict = verdict(split.long_success_late.mean >= 0.5);
        }
      }
    }
    out.push_back(b);
    out.push_back(two);
    out.push_back(cover);
    out.push_back(keep);
    out.push_back(up);
  }
}

}  // namespace mmrl::dashboard
