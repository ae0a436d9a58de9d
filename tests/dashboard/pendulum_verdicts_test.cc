// The pendulum verdicts of the scorecard flip with the data: hand-built
// ReportData (no store) for Figures 5, 6, 7 (retention) and 8 (the b floor
// and the trial-200 goals), once good (held) and once bad (did not hold).
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "core/pendulum/mlqc_snapshot.h"

#include "dashboard/analysis.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/sections/fig5_6.h"
#include "dashboard/sections/fig7.h"
#include "dashboard/sections/fig8.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A 'model' snapshot array in the layout of core/pendulum/mlqc_snapshot.h.
SnapshotArray Model(int module, double theta_c, double a21, double a22, double w0, double w_tt,
                    double p01, double p11, double R = 0.05) {
  namespace mm = pendulum::mlqc_model;
  SnapshotArray a;
  a.module = module;
  a.kind = pendulum::kModelSnapshot.kind;
  a.values.assign(mm::kLength, 0.0);
  a.values[mm::kThetaC] = theta_c;
  a.values[mm::kA21] = a21;
  a.values[mm::kA22] = a22;
  a.values[mm::kB] = 1.0;
  a.values[mm::kWr + 0] = w0;      // psi = (1, t, w, t^2, t w, w^2, T^2)
  a.values[mm::kWr + 3] = w_tt;    //
  a.values[mm::kWr + 6] = -R / 2;  //
  a.values[mm::kCentreTheta] = theta_c;
  a.values[mm::kM00] = 0.25;
  a.values[mm::kM11] = 4.0;
  a.values[mm::kCtrlValid] = 1.0;
  a.values[mm::kP01] = p01;
  a.values[mm::kP11] = p11;
  return a;
}
// SPEC 5.7-like controllers: a destabilising bottom, a stabilising top.
SnapshotArray Bottom(int module) {
  return Model(module, 0.0, -7.0, 0.3, -1, 0.5, -0.0178, -0.0659);
}
SnapshotArray Top(int module, double a21 = 7.5) {
  return Model(module, kPi, a21, -0.1, 1, -0.5, 1.69, 0.52);
}
SnapshotArray Neutral(int module) { return Model(module, 1.5, 0.0, 0.0, 0, 0.0, 0.0, 0.0); }

ClaimResult Find(const std::vector<ClaimResult>& claims, const std::string& text) {
  for (const ClaimResult& c : claims) {
    if (c.claim.find(text) != std::string::npos) return c;
  }
  ADD_FAILURE() << "no claim '" << text << "'";
  return {};
}

// A group of `seeds` pendulum runs of `trials` trials.
int AddGroup(ReportData* d, const std::string& sweep, const std::string& agent, int modules,
             int seeds, int trials, int switch_trial = 0) {
  Group g;
  g.sweep = sweep;
  g.experiment = "pendulum";
  g.agent = agent;
  g.trials = trials;
  g.label = "test";
  const int gi = static_cast<int>(d->groups.size());
  for (int s = 1; s <= seeds; ++s) {
    RunInfo r;
    r.run_id = static_cast<int64_t>(d->runs.size()) + 1;
    r.sweep = sweep;
    r.experiment = "pendulum";
    r.agent = agent;
    r.seed = s;
    r.trials = trials;
    r.modules = modules;
    r.switch_trial = switch_trial;
    // What a resolved configuration holds (SPEC 4 physics, SPEC 5.8 b1).
    r.dt = 0.01;
    r.g = 9.8;
    r.m = 1;
    r.l = 1;
    r.m2 = 0.2;
    r.l2 = 10;
    r.control_cost = 0.05;
    r.b_floor = 0.02;
    r.tau = 0.75;
    r.trial_time = switch_trial > 0 ? 40 : 20;
    r.learn_b = switch_trial > 0;
    r.group = gi;
    RunAggregate a;
    a.trials_to_criterion = 10;
    a.trial_reward.assign(trials, -10.0);
    a.trial_steps.assign(trials, static_cast<int>(r.trial_time / r.dt + 0.5));
    a.trial_condition.assign(trials, 0);
    a.trial_upright.assign(trials, 0.0);
    g.runs.push_back(static_cast<int>(d->runs.size()));
    d->runs.push_back(r);
    d->aggregates.push_back(std::move(a));
  }
  d->groups.push_back(std::move(g));
  return gi;
}

ReportData Figure56Data(int modules, bool good) {
  ReportData d;
  d.has_t_up = true;
  const int g = AddGroup(&d, "figure4-6", "mlqc", modules, 10, 100);
  for (int r : d.groups[g].runs) {
    ReportData::RunSnapshots rs;
    rs.run = r;
    rs.trial = 100;
    rs.arrays.push_back(Bottom(0));
    rs.arrays.push_back(good ? Top(1) : Top(1, /*a21=*/3.0));  // a21 < 4: no top module
    for (int i = 2; i < modules; ++i) rs.arrays.push_back(Neutral(i));
    d.latest_models.push_back(rs);
  }
  ReportData::GroupSnapshots gs;
  gs.group = g;
  gs.trial = 100;
  gs.arrays = d.latest_models.front().arrays;
  d.other_snapshots.push_back(gs);
  return d;
}

// A run of the default configuration B1 (R = 0.05, not learned).
RunInfo B1Run(double R = 0.05) {
  RunInfo run;
  run.control_cost = R;
  return run;
}

TEST(ModuleModelTest, ParsesTheSnapshotLayout) {
  const std::optional<ModuleModel> b = ParseModuleModel(Bottom(0), B1Run());
  ASSERT_TRUE(b.has_value());
  EXPECT_DOUBLE_EQ(b->a21, -7.0);
  EXPECT_DOUBLE_EQ(b->q_tt, -1.0);
  EXPECT_DOUBLE_EQ(b->R, 0.05);
  EXPECT_TRUE(std::isnan(b->peak));
  // A - BK = [[0, 1], [-7 + 20 * 0.0178, 0.3 + 20 * 0.0659]]: complex pair, Re = d / 2.
  EXPECT_NEAR(b->cl_max_re, 0.5 * (0.3 + 20 * 0.0659), 1e-12);
  EXPECT_TRUE(IsBottomModule(*b));
  const std::optional<ModuleModel> t = ParseModuleModel(Top(1), B1Run());
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(std::abs(t->peak), kPi, 1e-9);
  EXPECT_LT(t->cl_max_re, 0);
  EXPECT_TRUE(IsTopModule(*t, 0.75));
  EXPECT_FALSE(IsTopModule(*ParseModuleModel(Top(1, 3.0), B1Run()), 0.75));
  // SPEC 5.7's bottom solution (R = 0.1, a21 = -9.8, a22 = -0.1): 0.2796 +- 3.0893i.
  const std::optional<ModuleModel> spec =
      ParseModuleModel(Model(0, 0, -9.8, -0.1, -1, 0.5, -0.0178, -0.0659, 0.1), B1Run(0.1));
  EXPECT_NEAR(spec->cl_max_re, 0.2796, 1e-3);
  SnapshotArray short_array = Bottom(0);
  short_array.values.pop_back();
  EXPECT_FALSE(ParseModuleModel(short_array, B1Run()).has_value());
}

// R_i comes from the run's resolved configuration (as core's MlqcAgent::Ri):
// the task's control cost unless learn_r, then -2 w_TT; a configuration
// without control_cost falls back to -2 w_TT.
TEST(ModuleModelTest, ControlCostFromTheConfiguration) {
  EXPECT_DOUBLE_EQ(ParseModuleModel(Bottom(0), B1Run(0.1))->R, 0.1);  // w_TT = -0.025
  RunInfo learned = B1Run(0.1);
  learned.learn_r = true;
  EXPECT_DOUBLE_EQ(ParseModuleModel(Bottom(0), learned)->R, 0.05);
  EXPECT_DOUBLE_EQ(ParseModuleModel(Bottom(0), RunInfo())->R, 0.05);
}

TEST(PendulumVerdictsTest, Figure5FlipsWithTheTopModule) {
  for (const bool good : {true, false}) {
    const ReportData d = Figure56Data(2, good);
    const ClaimResult c = Find(ComputeSectionRows(d, ComputeGroupStats(d)), "With 2 modules");
    EXPECT_EQ(c.verdict, good ? Verdict::kHeld : Verdict::kNotHeld) << c.measured;
    EXPECT_NE(c.measured.find(good ? "10/10 learned seeds hold" : "0/10 learned seeds hold"),
              std::string::npos)
        << c.measured;
    if (good) {
      EXPECT_NE(c.measured.find("bottom a21 [-7.00, -7.00]"), std::string::npos) << c.measured;
      EXPECT_NE(c.measured.find("top a21 [+7.50, +7.50]"), std::string::npos) << c.measured;
    } else {
      EXPECT_NE(c.measured.find("no top (highest a21 +3.00"), std::string::npos) << c.measured;
    }
  }
}

TEST(PendulumVerdictsTest, Figure6FlipsWithTheTopModule) {
  for (const bool good : {true, false}) {
    const ReportData d = Figure56Data(8, good);
    const ClaimResult c = Find(ComputeSectionRows(d, ComputeGroupStats(d)), "With 8 modules");
    EXPECT_EQ(c.verdict, good ? Verdict::kHeld : Verdict::kNotHeld) << c.measured;
  }
}

TEST(PendulumVerdictsTest, Figure5WithoutALearnedSeedIsNotMeasurable) {
  ReportData d = Figure56Data(2, true);
  for (RunAggregate& a : d.aggregates) a.trials_to_criterion = INFINITY;
  const ClaimResult c = Find(ComputeSectionRows(d, ComputeGroupStats(d)), "With 2 modules");
  EXPECT_EQ(c.verdict, Verdict::kNotMeasurable) << c.measured;
}

// MLQC(2) from exact initial models (sweep figure5-exact, exact_init): the
// first `holding` seeds have a bottom and a top module, the others no top.
ReportData ExactInitData(int holding) {
  ReportData d = Figure56Data(2, true);
  d.groups[0].sweep = "figure5-exact";
  for (RunInfo& r : d.runs) {
    r.sweep = "figure5-exact";
    r.exact_init = true;
  }
  for (size_t i = 0; i < d.latest_models.size(); ++i) {
    if (static_cast<int>(i) >= holding) d.latest_models[i].arrays[1] = Top(1, /*a21=*/3.0);
  }
  return d;
}

TEST(PendulumVerdictsTest, Figure5FromExactInitialModelsFlipsAtSixOfTen) {
  struct Case {
    int holding;
    Verdict want;
  };
  for (const Case& k : {Case{10, Verdict::kHeld}, Case{6, Verdict::kHeld},
                        Case{5, Verdict::kNotHeld}, Case{0, Verdict::kNotHeld}}) {
    const ReportData d = ExactInitData(k.holding);
    const std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
    const ClaimResult c = Find(claims, "From exact initial models plus learning");
    EXPECT_EQ(c.verdict, k.want) << k.holding << ": " << c.measured;
    EXPECT_NE(c.measured.find(absl::StrCat(k.holding, "/10 seeds hold")), std::string::npos)
        << c.measured;
    // The exact-init group is not the random-models Figure 5 (nor Figure 7) group.
    EXPECT_EQ(Find(claims, "With 2 modules").verdict, Verdict::kNotRun);
    EXPECT_EQ(Find(claims, "MLQC(2) learns the swing-up").verdict, Verdict::kNotRun);
  }
  // Without such a group the row is not run, and a random-models group does not fill it.
  const ReportData random = Figure56Data(2, true);
  EXPECT_EQ(Find(ComputeSectionRows(random, ComputeGroupStats(random)),
                 "From exact initial models plus learning")
                .verdict,
            Verdict::kNotRun);
}

// MLQC(2) in the sweep figure7, every seed learned at trial 10; `kept` of
// trials 91-100 swung up in every seed.
ReportData RetentionData(int kept) {
  ReportData d;
  d.has_t_up = true;
  const int g = AddGroup(&d, "figure7", "mlqc", 2, 10, 100);
  for (int r : d.groups[g].runs) {
    for (int t = 91; t < 91 + kept; ++t) d.aggregates[r].trial_upright[t - 1] = 15;
  }
  return d;
}

TEST(PendulumVerdictsTest, Mlqc2RetentionFloorAndGoalFlip) {
  struct Case {
    int kept;
    Verdict floor, goal;
  };
  for (const Case& k :
       {Case{9, Verdict::kHeld, Verdict::kHeld}, Case{6, Verdict::kHeld, Verdict::kNotHeld},
        Case{3, Verdict::kNotHeld, Verdict::kNotHeld}}) {
    const ReportData d = RetentionData(k.kept);
    const std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
    const ClaimResult floor = Find(claims, "MLQC(2) learns the swing-up");
    const ClaimResult goal = Find(claims, "MLQC(2) learns reliably and keeps");
    EXPECT_EQ(floor.verdict, k.floor) << k.kept << ": " << floor.measured;
    EXPECT_EQ(goal.verdict, k.goal) << k.kept << ": " << goal.measured;
    EXPECT_NE(floor.measured.find("over trials 91-100"), std::string::npos) << floor.measured;
  }
  // The learned fraction decides the goal too: 7/10 learned is not >= 8/10.
  ReportData d = RetentionData(10);
  for (int i = 0; i < 3; ++i) d.aggregates[i].trials_to_criterion = INFINITY;
  EXPECT_EQ(Find(ComputeSectionRows(d, ComputeGroupStats(d)), "MLQC(2) learns reliably").verdict,
            Verdict::kNotHeld);
}

// Retention is a fraction: its interval stays in [0, 1]. Nine seeds keep all
// of trials 91-100 and one keeps 6: the t interval's upper end, 0.96 + 2.26 *
// 0.126 / sqrt(10) = 1.05, is clipped to 1; the mean is unchanged.
TEST(PendulumVerdictsTest, RetentionIntervalStaysWithinZeroAndOne) {
  ReportData d = RetentionData(10);
  for (int t = 97; t <= 100; ++t) d.aggregates[0].trial_upright[t - 1] = 0;
  const LearningSummary ls = SummariseLearning(d, 0, kLearnedWithinTrials);
  ASSERT_EQ(ls.retention.n, 10);
  EXPECT_DOUBLE_EQ(ls.retention.mean, 0.96);
  EXPECT_DOUBLE_EQ(ls.retention.hi, 1.0);
  EXPECT_NEAR(ls.retention.lo, 0.96 - 2.2621571628 * std::sqrt(0.016) / std::sqrt(10.0), 1e-9);
}

// B1 (figure7, preset b1) and b2 (figure7-b2, preset b2) MLQC(2/4/8)
// groups: every seed learned at trial `L[preset][k]` of MLQC(kFigure7Modules[k]),
// `kept[preset]` of trials 91-100 swung up.
ReportData B1AndB2Data(const int (&kept)[2], const double (&L)[2][3]) {
  ReportData d;
  d.has_t_up = true;
  for (int p = 0; p < 2; ++p) {
    for (int k = 0; k < 3; ++k) {
      const int g =
          AddGroup(&d, p == 0 ? "figure7" : "figure7-b2", "mlqc", kFigure7Modules[k], 10, 100);
      for (int r : d.groups[g].runs) {
        d.runs[r].preset = p == 0 ? "b1" : "b2";
        d.aggregates[r].trials_to_criterion = L[p][k];
        for (int t = 91; t < 91 + kept[p]; ++t) d.aggregates[r].trial_upright[t - 1] = 15;
      }
    }
  }
  return d;
}

TEST(PendulumVerdictsTest, B2GoalRowsFlipAndLeaveTheB1RowsAlone) {
  struct Case {
    int kept[2];
    double L[2][3];
    Verdict b1_goal, b2_goal, b1_fast, b2_fast;
  };
  const Case cases[] = {
      {{3, 9},
       {{10, 5, 5}, {1, 2, 3}},
       Verdict::kNotHeld,
       Verdict::kHeld,
       Verdict::kNotHeld,
       Verdict::kHeld},
      {{9, 3},
       {{5, 10, 10}, {4, 2, 2}},
       Verdict::kHeld,
       Verdict::kNotHeld,
       Verdict::kHeld,
       Verdict::kNotHeld},
      // A tie of the medians is not "fastest".
      {{9, 9},
       {{5, 5, 10}, {2, 2, 2}},
       Verdict::kHeld,
       Verdict::kHeld,
       Verdict::kNotHeld,
       Verdict::kNotHeld},
  };
  for (const Case& k : cases) {
    const ReportData d = B1AndB2Data(k.kept, k.L);
    const std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
    const ClaimResult b1_goal = Find(claims, "MLQC(2) learns reliably and keeps");
    const ClaimResult b2_goal = Find(claims, "Revised reading b2: MLQC(2) learns reliably");
    const ClaimResult b1_fast = Find(claims, "MLQC(2) learns fastest");
    const ClaimResult b2_fast = Find(claims, "Revised reading b2: MLQC(2) learns fastest");
    EXPECT_EQ(b1_goal.verdict, k.b1_goal) << b1_goal.measured;
    EXPECT_EQ(b2_goal.verdict, k.b2_goal) << b2_goal.measured;
    EXPECT_EQ(b1_fast.verdict, k.b1_fast) << b1_fast.measured;
    EXPECT_EQ(b2_fast.verdict, k.b2_fast) << b2_fast.measured;
    EXPECT_NE(b2_goal.measured.find("in figure7-b2"), std::string::npos) << b2_goal.measured;
    EXPECT_EQ(b1_goal.measured.find("figure7-b2"), std::string::npos) << b1_goal.measured;
  }
  // Without a b2 group there are no b2 rows; the B1 rows are unchanged.
  ReportData d = RetentionData(9);
  const std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
  for (const ClaimResult& c : claims) EXPECT_EQ(c.claim.find("b2"), std::string::npos) << c.claim;
  EXPECT_EQ(Find(claims, "MLQC(2) learns reliably and keeps").verdict, Verdict::kHeld);
}

// Figure 8: 4 modules, switch after trial 50, 200 trials of 40 s.
ReportData Figure8Data(bool good) {
  ReportData d;
  d.has_t_up = true;
  d.has_a21 = true;
  const int T = 200, sw = 50;
  const int g = AddGroup(&d, "figure8", "mlqc", 4, 10, T, sw);
  for (int r : d.groups[g].runs) {
    RunAggregate& a = d.aggregates[r];
    a.a21.assign(4, std::vector<double>(T, 0.0));
    a.b.assign(4, std::vector<double>(T, 1.0));
    const double at_switch[2][4] = {{-9, -8, 8, 9}, {-9, 8, 9, 9}};
    const double at_end[2][4] = {{-9, 9, -1, 1}, {-9, 9, 8, -7}};
    for (int m = 0; m < 4; ++m) {
      a.a21[m][sw - 1] = at_switch[good ? 0 : 1][m];
      a.a21[m][T - 1] = at_end[good ? 0 : 1][m];
      if (!good) a.b[m][sw - 1] = 0.02;  // collapsed to the floor
    }
    for (int t = 1; t <= T; ++t) {
      a.trial_condition[t - 1] = (t > sw && (t - sw) % 2 == 1) ? 1 : 0;  // trial 51 is long
      const bool long_trial = a.trial_condition[t - 1] == 1;
      const bool late = t > T - 20;
      double avg = -0.9, up = 0;  // average reward per second, upright seconds
      if (t >= 41 && t <= sw) avg = 0.4, up = 20;
      if (late && !long_trial && good) avg = 0.5, up = 20;
      if (late && long_trial && good) avg = 0.1, up = 15;
      a.trial_reward[t - 1] = avg * 40;
      a.trial_upright[t - 1] = up;
    }
  }
  return d;
}

TEST(PendulumVerdictsTest, Figure8FloorAndGoalsFlip) {
  for (const bool good : {true, false}) {
    const ReportData d = Figure8Data(good);
    const std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
    const Verdict want = good ? Verdict::kHeld : Verdict::kNotHeld;
    for (const char* text :
         {"torque gain b does not collapse", "split 2+2 (the paper", "cover the 4 regimes",
          "keeps swinging up after the switch", "long pendulum {0.2,10} is swung up"}) {
      const ClaimResult c = Find(claims, text);
      EXPECT_EQ(c.verdict, want) << text << " (" << (good ? "good" : "bad")
                                 << " data): " << c.measured;
    }
    // The phase-1 floor holds in both (trials 41-50 on {1,1}).
    EXPECT_EQ(Find(claims, "swung up in the stationary phase").verdict, Verdict::kHeld);
    const Figure8Split s = MeasureFigure8(d, PickFigure8Group(d));
    EXPECT_EQ(s.late_first, 181);
    EXPECT_EQ(s.early_last, 70);
    EXPECT_EQ(s.covered, good ? 10 : 0);
    EXPECT_NEAR(s.long_success_late.mean, good ? 1.0 : 0.0, 1e-12);
    EXPECT_NEAR(s.short_reward_late.mean, good ? 0.5 : -0.9, 1e-12);
    EXPECT_NEAR(s.long_reward_change.mean, good ? 1.0 : 0.0, 1e-12);
  }
}

TEST(PendulumVerdictsTest, Figure8BHeldAtItsTaskValueIsNotMeasurable) {
  ReportData d = Figure8Data(true);
  for (RunInfo& r : d.runs) r.learn_b = false;
  const ClaimResult c =
      Find(ComputeSectionRows(d, ComputeGroupStats(d)), "torque gain b does not collapse");
  EXPECT_EQ(c.verdict, Verdict::kNotMeasurable) << c.measured;
}

TEST(PendulumVerdictsTest, RankTestsCompareMlqcAndTheActorCriticOnOneEnvironment) {
  ReportData d;
  d.has_t_up = true;
  const int mlqc = AddGroup(&d, "robustness", "mlqc", 2, 5, 100);
  const int ac = AddGroup(&d, "robustness", "actor-critic", 0, 5, 100);
  for (int g : {mlqc, ac}) {
    d.groups[g].env_key = "control_cost=0.05;";
    for (int r : d.groups[g].runs) {
      d.runs[r].control_cost = 0.05;
      d.aggregates[r].final_reward = g == mlqc ? 5.0 + r : -10.0 - r;
    }
  }
  std::vector<Comparison> c = ComputeComparisons(d, ComputeGroupStats(d));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].mmrl_group, mlqc);
  EXPECT_EQ(c[0].baseline_group, ac);
  EXPECT_DOUBLE_EQ(c[0].p_mmrl_better, 1.0);
  EXPECT_FALSE(c[0].test.paired) << "5 seeds are too few pairs";
  // At another R (another environment) the rewards are on another scale: no
  // comparison.
  d.groups[mlqc].env_key = "control_cost=0.1;";
  c = ComputeComparisons(d, ComputeGroupStats(d));
  EXPECT_TRUE(c.empty());
}

TEST(PendulumVerdictsTest, HandBuiltDataRendersWithoutRunningAnything) {
  // The page renders from the same hand-built data (no store): Figures 5 and
  // 6 draw the prediction, reward and all-seed charts.
  ReportData d = Figure56Data(2, true);
  ReportSummary summary;
  const std::string html = RenderReport(d, &summary);
  EXPECT_NE(html.find("learned reward models"), std::string::npos);
  EXPECT_NE(html.find("every seed after trial 100"), std::string::npos);
  EXPECT_GE(summary.charts, 3);
}

}  // namespace
}  // namespace mmrl::dashboard
