// Experiment tests: the paper's continuous claims (Section 5, Figures 5, 7
// and 8) against SPEC section 8's *floor* tier, on the shipped sweep files.
// The goal tier (the paper's own claims) is asserted where it holds (MLQC(2)
// under the b2 preset; Figure 8's short pendulum after the switch) and
// printed where it does not; see the notes of issue 4. Label "experiment".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "checks/mlqc_model.h"
#include "checks/spec8.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"
#include "tests/experiments/sweep_runs.h"

namespace mmrl {
namespace {

using pendulum::kPi;

using exptest::RunSweepFile;
using exptest::SweepRuns;

double Upright(const TrialMetrics& t) { return FindValue(t.scalars, "upright_time", -1); }

// Per-trial upright times (NaN where a trial has none), for checks/spec8.h.
std::vector<double> UprightTimes(const std::vector<TrialMetrics>& trials) {
  std::vector<double> out;
  for (const TrialMetrics& t : trials) out.push_back(FindValue(t.scalars, "upright_time", NAN));
  return out;
}

// SPEC 8's learning trial L (checks::LearningTrial); 0 if none.
int LearningTrial(const std::vector<TrialMetrics>& trials) {
  const double L = checks::LearningTrial(UprightTimes(trials));
  return std::isinf(L) ? 0 : static_cast<int>(L);
}

// Retention: the fraction of trials 91-100 with t_up >= 10 s.
double Retention(const std::vector<TrialMetrics>& trials) {
  return checks::SuccessFraction(UprightTimes(trials), 91, 100);
}

double Median(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return -1;
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

TEST(PendulumFiguresTest, FrozenExactModelsSwingUp) {
  // SPEC 8 floor: exact local models, no learning, tau = 1, R = 0.1, sigma = 0.5.
  pendulum::PendulumOptions env;
  env.R = 0.1;
  pendulum::MlqcOptions o;
  o.tau = 1.0;
  o.sigma0 = 0.5;
  o.anneal_eta = 0;      // sigma stays at 0.5
  o.init_m_theta = 1e6;  // no spatial prior: prediction errors alone decide
  int swung = 0;
  double mean_j = 0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    pendulum::PendulumRun<pendulum::MlqcAgent> run(env, o, seed);
    auto& agent = run.agent();
    agent.set_frozen(true);
    Eigen::Matrix<double, 7, 1> bottom, top;
    bottom << -1, 0, 0, 0.5, 0, 0, -0.05;  // r = -cos t ~ -1 + t^2/2
    top << 1, 0, 0, -0.5, 0, 0, -0.05;     // r = cos t ~ 1 - t^2/2 around pi
    agent.SetModel(0, 0.0, -9.8, -0.1, 1.0, 0.0, bottom);
    agent.SetModel(1, kPi, 9.8, -0.1, 1.0, 0.0, top);
    TrialMetrics m;
    bool up = false;
    double j = 0;
    for (int t = 1; t <= 30; ++t) {
      run.RunTrial(&m);
      up = up || Upright(m) >= 10;
      if (t > 20) j += m.reward / 10;
    }
    swung += up;
    mean_j += j / 10;
    std::printf("frozen exact seed %2d: J(21-30) = %+.2f\n", static_cast<int>(seed), j);
  }
  EXPECT_EQ(swung, 10);
  EXPECT_GE(mean_j, 3.0);
  EXPECT_LE(mean_j, 10.0);
}

// SPEC 8's Figure 5 check (checks/mlqc_model.h, the one the report applies)
// on a 2-module run at its trial-`trial` "model" snapshot, with R_i from the
// run's resolved configuration: the module with the lower a21 is the bottom
// one, the other the top one.
struct Figure5Check {
  bool present = false;  // both modules have a snapshot at `trial`
  bool ok = false;
  checks::ModuleModel bottom{}, top{};
};

Figure5Check CheckFigure5(const v1::RunSpec& spec, const RunResult& result, int trial) {
  const checks::ControlCost cost{spec.pendulum().control_cost(), spec.mlqc().learn_r()};
  std::vector<checks::ModuleModel> models;
  for (const ModuleSnapshot& s : result.snapshots) {
    if (s.kind != "model" || s.trial != trial) continue;
    if (auto m = checks::ReadModuleModel(s.module, s.values, cost)) models.push_back(*m);
  }
  Figure5Check c;
  if (models.size() != 2) return c;
  c.present = true;
  const checks::Figure5Seed band = checks::CheckFigure5(models, spec.mlqc().tau());
  c.ok = band.ok;
  c.bottom = models[band.lowest];
  c.top = models[band.highest];
  return c;
}

TEST(PendulumFiguresTest, Figure7AndFigure5) {
  const SweepRuns sweep = RunSweepFile("figure7.json");
  std::map<std::string, std::vector<int>> learned_at;  // arm -> L of learned seeds
  std::map<std::string, int> seeds, learned;
  std::map<std::string, std::vector<double>> retention;
  int fig5_ok = 0, fig5_n = 0;
  for (size_t r = 0; r < sweep.runs.size(); ++r) {
    const v1::RunSpec& spec = sweep.runs[r].spec;
    const auto& trials = sweep.results[r].trials;
    char name[64];  // snprintf: g++ 12 -Wrestrict misfires on string concatenation here
    if (spec.agent() == "mlqc") {
      std::snprintf(name, sizeof name, "mlqc(%d)/%d", spec.mlqc().modules(), spec.trials());
    } else {
      std::snprintf(name, sizeof name, "%s/%d", spec.agent().c_str(), spec.trials());
    }
    const std::string arm = name;
    const int L = LearningTrial(trials);
    ++seeds[arm];
    std::printf("%-20s seed %2d: L = %s", arm.c_str(), static_cast<int>(spec.seed()),
                L ? std::to_string(L).c_str() : "none");
    if (L) {
      ++learned[arm];
      learned_at[arm].push_back(L);
      if (spec.trials() >= 100) retention[arm].push_back(Retention(trials));
      std::printf(", retention %.1f", Retention(trials));
    }
    std::printf("\n");
    // Figure 5 (SPEC 8) for the learned MLQC(2) seeds.
    if (arm == "mlqc(2)/100" && L) {
      ++fig5_n;
      const Figure5Check c = CheckFigure5(spec, sweep.results[r], 100);
      if (c.present) {
        fig5_ok += c.ok;
        std::printf(
            "  fig5: bottom a21 %+.2f Qtt %+.2f maxRe %+.2f | top a21 %+.2f Qtt %+.2f peak %+.2f "
            "maxRe %+.2f -> %s\n",
            c.bottom.a21, c.bottom.q_tt, c.bottom.cl_max_re, c.top.a21, c.top.q_tt, c.top.peak,
            c.top.cl_max_re, c.ok ? "ok" : "no");
      }
    }
  }
  for (const auto& [arm, n] : seeds) {
    double ret = 0;
    for (double x : retention[arm]) ret += x;
    ret = retention[arm].empty() ? 0 : ret / retention[arm].size();
    std::printf("%-20s learned %d/%d, median L %.1f, retention %.2f\n", arm.c_str(), learned[arm],
                n, Median(learned_at[arm]), ret);
  }
  std::printf("Figure 5 check holds in %d of %d learned MLQC(2) seeds\n", fig5_ok, fig5_n);
  // Floor tier (SPEC 8).
  EXPECT_GE(learned["mlqc(2)/100"], 5);
  EXPECT_LE(Median(learned_at["mlqc(2)/100"]), 40);
  double ret2 = 0;
  for (double x : retention["mlqc(2)/100"]) ret2 += x;
  EXPECT_GE(ret2 / std::max<size_t>(1, retention["mlqc(2)/100"].size()), 0.5);
  EXPECT_GE(learned["mlqc(4)/100"], 8);
  EXPECT_GE(learned["mlqc(8)/100"], 8);
  EXPECT_LE(learned["actor-critic/100"], 2);
  // What holds beyond the floor in this implementation (measured 10/10, median L ~160).
  EXPECT_GE(learned["actor-critic/1000"], 8);
  EXPECT_GT(Median(learned_at["actor-critic/1000"]), Median(learned_at["mlqc(2)/100"]));
}

// The b2 preset (B1 with RLS-with-forgetting dynamics and tau_p = 0.05 s),
// the reading the search of sweeps/search/ found: SPEC 8's *goal* tier for
// MLQC(2) holds on seeds 1-10 (measured 10/10, median L 2, retention 0.88;
// 38/40 over seeds 1-40). "MLQC(2) fastest" does not: every n has median L 2.
TEST(PendulumFiguresTest, Figure7B2GoalTier) {
  const SweepRuns sweep = RunSweepFile("figure7-b2.json");
  std::map<int, std::vector<int>> learned_at;
  std::map<int, std::vector<double>> retention;
  int fig5_ok = 0;
  for (size_t r = 0; r < sweep.runs.size(); ++r) {
    const v1::RunSpec& spec = sweep.runs[r].spec;
    const auto& trials = sweep.results[r].trials;
    const int n = spec.mlqc().modules();
    const int L = LearningTrial(trials);
    std::printf("b2 mlqc(%d) seed %2d: L = %s, retention %.1f\n", n, static_cast<int>(spec.seed()),
                L ? std::to_string(L).c_str() : "none", Retention(trials));
    if (!L) continue;
    learned_at[n].push_back(L);
    retention[n].push_back(Retention(trials));
    if (n != 2) continue;
    const Figure5Check c = CheckFigure5(spec, sweep.results[r], 100);
    ASSERT_TRUE(c.present);
    fig5_ok += c.ok;
  }
  auto mean = [](const std::vector<double>& x) {
    double s = 0;
    for (double v : x) s += v;
    return x.empty() ? 0.0 : s / x.size();
  };
  for (int n : {2, 4, 8}) {
    std::printf("b2 mlqc(%d): learned %zu/10, median L %.1f, retention %.2f\n", n,
                learned_at[n].size(), Median(learned_at[n]), mean(retention[n]));
  }
  std::printf("b2 Figure 5 check holds in %d of %zu learned MLQC(2) seeds\n", fig5_ok,
              learned_at[2].size());
  // Goal tier (SPEC 8) for MLQC(2).
  EXPECT_GE(learned_at[2].size(), 8u);
  EXPECT_LE(Median(learned_at[2]), 40);
  EXPECT_GE(mean(retention[2]), 0.8);
  EXPECT_GE(learned_at[4].size(), 8u);
  EXPECT_GE(learned_at[8].size(), 8u);
  EXPECT_GE(fig5_ok, 6);  // SPEC 8's Figure 5 band (>= 6/10 seeds)
}

// SPEC 8, Fig. 5: "with exact initial models plus learning, this holds in
// >= 6/10 seeds". MLQC(2) (B1) started from SPEC 5.7's exact local models
// (exact_init) learns for 100 trials; the Figure 5 check is applied to every
// seed (learned or not) at its trial-100 snapshot. Measured: 10/10 hold.
TEST(PendulumFiguresTest, Figure5FromExactInitialModels) {
  const SweepRuns sweep = RunSweepFile("figure5-exact.json");
  ASSERT_EQ(sweep.runs.size(), 10u);
  int fig5_ok = 0;
  for (size_t r = 0; r < sweep.runs.size(); ++r) {
    const v1::RunSpec& spec = sweep.runs[r].spec;
    ASSERT_TRUE(spec.mlqc().exact_init());
    ASSERT_EQ(spec.mlqc().modules(), 2);
    const auto& trials = sweep.results[r].trials;
    const Figure5Check c = CheckFigure5(spec, sweep.results[r], 100);
    ASSERT_TRUE(c.present);
    fig5_ok += c.ok;
    const int L = LearningTrial(trials);
    std::printf(
        "exact-init seed %2d: L = %s | bottom a21 %+.2f Qtt %+.2f maxRe %+.2f | top a21 %+.2f Qtt "
        "%+.2f peak %+.2f maxRe %+.2f -> %s\n",
        static_cast<int>(spec.seed()), L ? std::to_string(L).c_str() : "none", c.bottom.a21,
        c.bottom.q_tt, c.bottom.cl_max_re, c.top.a21, c.top.q_tt, c.top.peak, c.top.cl_max_re,
        c.ok ? "ok" : "no");
  }
  std::printf("exact-init Figure 5 check holds in %d of 10 seeds\n", fig5_ok);
  EXPECT_GE(fig5_ok, 6);  // SPEC 8's band
}

TEST(PendulumFiguresTest, Figure8FirstPhase) {
  const SweepRuns sweep = RunSweepFile("figure8.json");
  int both_sides = 0, two_two = 0, b_ok = 0, runs = 0;
  double short_reward = 0, short_up_all = 0, long_up_all = 0;
  for (size_t r = 0; r < sweep.runs.size(); ++r) {
    // The MLQC runs; the sweep's oracles (mlqc-oracle, mlqc-exact) are yardsticks.
    if (sweep.runs[r].spec.agent() != "mlqc") continue;
    ++runs;
    const auto& trials = sweep.results[r].trials;
    const TrialMetrics& t50 = trials[49];
    std::vector<double> a21, b;
    for (const auto& m : t50.module_scalars) {
      a21.push_back(FindValue(m, "a21"));
      b.push_back(FindValue(m, "b"));
    }
    const checks::SignSplit split = checks::SplitOfA21(a21);
    const int neg = split.negative, n = static_cast<int>(a21.size());
    const double b_max = *std::max_element(b.begin(), b.end());
    both_sides += split.both_sides();
    two_two += split.two_two();
    b_ok += checks::BNotCollapsed(b_max);  // the torque gain has not collapsed to its floor (0.02)
    double r4150 = 0;
    for (int t = 41; t <= 50; ++t) r4150 += trials[t - 1].reward / 40 / 10;
    short_reward += r4150;
    // Second phase (goal tier, reported only).
    double short_late = 0, long_late = 0;
    int ns = 0, nl = 0;
    std::vector<int> conditions;
    for (const TrialMetrics& m : trials) conditions.push_back(m.condition);
    for (int t = 181; t <= 200; ++t) {
      const TrialMetrics& m = trials[t - 1];
      (m.condition == 0 ? short_late : long_late) += m.reward / 40;
      ++(m.condition == 0 ? ns : nl);
    }
    const std::vector<double> upright = UprightTimes(trials);
    const double short_up = checks::SuccessFraction(upright, 181, 200, conditions, 0);
    const double long_up = checks::SuccessFraction(upright, 181, 200, conditions, 1);
    std::printf(
        "figure8 seed %2d: split %d-%d, b_max %.2f, reward 41-50 %+.3f | trials 181-200: short "
        "%+.3f, long %+.3f, long swing-ups %.0f%%\n",
        static_cast<int>(sweep.runs[r].spec.seed()), neg, n - neg, b_max, r4150, short_late / ns,
        long_late / nl, 100 * long_up);
    short_up_all += short_up;
    long_up_all += long_up;
  }
  ASSERT_EQ(runs, 10);
  short_reward /= runs;
  std::printf("figure8: both sides %d/10, 2+2 %d/10, mean reward 41-50 %+.3f, b ok %d/10\n",
              both_sides, two_two, short_reward, b_ok);
  std::printf("figure8 trials 181-200: short swing-ups %.0f%%, long swing-ups %.0f%%\n",
              100 * short_up_all / runs, 100 * long_up_all / runs);
  EXPECT_GE(both_sides, 9);
  EXPECT_GE(two_two, 4);
  EXPECT_GE(short_reward, 0.2);
  EXPECT_GE(b_ok, 9);
  // Second phase (goal tier): the short pendulum keeps swinging up after the
  // switch (measured 90% of short trials 181-200 with RLS forgetting over 10 s;
  // 54% with B1's NLMS). The long pendulum's swing-up and the regime coverage
  // at trial 200 do not hold under any reading tried (issue 4), so they are
  // printed above, not asserted.
  EXPECT_GE(short_up_all / runs, 0.75);
}

TEST(PendulumFiguresTest, Figure4To6SweepExpands) {
  auto sweep = runner::ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/figure4-6.json");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  auto runs = runner::ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  EXPECT_EQ(runs->size(), 20u);
  EXPECT_EQ((*runs)[0].spec.trace_trials_size(), 1);
}

}  // namespace
}  // namespace mmrl
