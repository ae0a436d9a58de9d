// The pendulum oracle baselines (core/pendulum/mlqc.h: oracle_condition,
// exact_models) and Figure 8's handover metrics (core/pendulum/pendulum_run.h).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"

namespace mmrl::pendulum {
namespace {

// Figure 8's task, shortened: {1, 1} for trials 1-2, then {0.2, 10}, {1, 1}, ...
PendulumOptions SwitchingTask() {
  PendulumOptions env;
  env.trial_time = 6.0;
  env.switch_trial = 2;
  return env;
}

std::vector<double> ModuleValues(const TrialMetrics& m, const char* name) {
  std::vector<double> v;
  for (const auto& values : m.module_scalars) v.push_back(FindValue(values, name, NAN));
  return v;
}

TEST(MlqcOracleTest, TaskInfoCarriesBothConditions) {
  const TaskInfo one = TaskInfoOf(PendulumOptions{});
  EXPECT_EQ(one.num_conditions, 1);
  const TaskInfo two = TaskInfoOf(SwitchingTask());
  EXPECT_EQ(two.num_conditions, 2);
  EXPECT_DOUBLE_EQ(two.cond_g_over_l[0], 9.8);
  EXPECT_DOUBLE_EQ(two.cond_g_over_l[1], 0.98);
  EXPECT_DOUBLE_EQ(two.cond_b[0], 1.0);
  EXPECT_DOUBLE_EQ(two.cond_b[1], 1.0 / (0.2 * 10 * 10));  // 0.05 (SPEC 8)
  EXPECT_DOUBLE_EQ(two.cond_damping[1], 0.1 / (0.2 * 10 * 10));
}

// The oracle's responsibility lives on the true condition's modules only:
// modules 0, 1 serve {1, 1} and 2, 3 serve {0.2, 10}; the others' lambda is
// exactly 0 at every step, so they learn nothing on the other pendulum.
TEST(MlqcOracleTest, ResponsibilityFollowsTheTrueCondition) {
  MlqcOptions o = Figure8Mlqc();
  o.oracle_condition = true;
  PendulumRun<MlqcAgent> run(SwitchingTask(), o, 5, {1, 2, 3, 4});
  EXPECT_EQ(run.agent().ModuleCondition(0), 0);
  EXPECT_EQ(run.agent().ModuleCondition(1), 0);
  EXPECT_EQ(run.agent().ModuleCondition(2), 1);
  EXPECT_EQ(run.agent().ModuleCondition(3), 1);
  TrialMetrics m;
  std::vector<double> a21_before = {};
  for (int trial = 1; trial <= 4; ++trial) {
    run.RunTrial(&m);
    const int c = m.condition;
    EXPECT_EQ(c, trial == 3 ? 1 : 0);
    const size_t cols = m.trace_columns.size();
    ASSERT_EQ(cols, 8u);
    for (size_t row = 0; row < m.trace.size() / cols; ++row) {
      const double* lambda = &m.trace[row * cols + 4];
      for (int i = 0; i < 4; ++i) {
        if (i / 2 != c) {
          ASSERT_EQ(lambda[i], 0.0) << "trial " << trial << " module " << i;
        }
      }
      ASSERT_NEAR(lambda[2 * c] + lambda[2 * c + 1], 1.0, 1e-12);
    }
    const std::vector<double> a21 = ModuleValues(m, "a21");
    if (trial == 2) {  // a second {1, 1} trial: the {0.2, 10} modules did not move
      EXPECT_EQ(a21[2], a21_before[2]);
      EXPECT_EQ(a21[3], a21_before[3]);
      EXPECT_NE(a21[0], a21_before[0]);
    }
    a21_before = a21;
  }
}

TEST(MlqcOracleTest, ExactModelsHoldEachConditionsLinearisation) {
  MlqcOptions o = Figure8Mlqc();
  o.exact_models = true;
  PendulumRun<MlqcAgent> run(SwitchingTask(), o, 5);
  TrialMetrics m;
  const double expected_a21[4] = {-9.8, 9.8, -0.98, 0.98};
  const double expected_b[4] = {1.0, 1.0, 0.05, 0.05};
  for (int trial = 1; trial <= 4; ++trial) {
    run.RunTrial(&m);
    const std::vector<double> a21 = ModuleValues(m, "a21"), b = ModuleValues(m, "b");
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(a21[i], expected_a21[i], 1e-12) << "module " << i;
      EXPECT_NEAR(b[i], expected_b[i], 1e-12) << "module " << i;
      // Near its linearisation point the module predicts the pendulum it serves.
      const int c = i / 2;
      const double ml2 = c == 0 ? 1.0 : 0.2 * 100, l = c == 0 ? 1.0 : 10.0;
      const double th = (i % 2 == 1 ? kPi : 0.0) + 0.01;
      const double truth = (-(ml2 / (l * l)) * 9.8 * l * std::sin(th) - 0.1 * 0.3 + 0.5) / ml2;
      EXPECT_NEAR(run.agent().PredictAccel(i, th, 0.3, 0.5), truth, 2e-4) << "module " << i;
    }
  }
}

TEST(MlqcOracleTest, SlopeConditionSplitsOnALogScale) {
  const PendulumOptions env = SwitchingTask();
  EXPECT_EQ(SlopeCondition(-9.8, env), 0);
  EXPECT_EQ(SlopeCondition(9.8, env), 0);
  EXPECT_EQ(SlopeCondition(0.98, env), 1);
  EXPECT_EQ(SlopeCondition(-0.5, env), 1);
  EXPECT_EQ(SlopeCondition(0.0, env), 1);
  // The geometric mean sqrt(9.8 * 0.98) = 3.099 divides them.
  EXPECT_EQ(SlopeCondition(3.0, env), 1);
  EXPECT_EQ(SlopeCondition(3.2, env), 0);
}

// The handover metrics agree with the trace they summarise: with exact
// (unlearned) models the modules serving the trial's condition are known,
// so the delay and the false switches follow from the lambda columns.
TEST(MlqcOracleTest, HandoverMetricsAgreeWithTheTrace) {
  MlqcOptions o = Figure8Mlqc();
  o.exact_models = true;
  const PendulumOptions env = SwitchingTask();
  PendulumRun<MlqcAgent> run(env, o, 11, {1, 2, 3, 4, 5, 6});
  const int hold = static_cast<int>(kSwitchHold / env.dt + 0.5);
  TrialMetrics m;
  int handed = 0;
  for (int trial = 1; trial <= 6; ++trial) {
    run.RunTrial(&m);
    const size_t cols = m.trace_columns.size();
    const size_t rows = m.trace.size() / cols;
    ASSERT_EQ(static_cast<int>(rows), m.steps);
    int first = -1, switches = 0, against = 0;
    bool held = false;
    double sum = 0;
    for (size_t k = 0; k < rows; ++k) {
      const double* lambda = &m.trace[k * cols + 4];
      const double s = (m.condition == 0 ? lambda[0] + lambda[1] : lambda[2] + lambda[3]);
      sum += s;
      if (first < 0) {
        if (s > 0.5) first = static_cast<int>(k), held = true;
        continue;
      }
      against = (s > 0.5) == held ? 0 : against + 1;
      if (against >= hold) held = !held, against = 0, switches += held ? 0 : 1;
    }
    const auto& sc = m.scalars;
    EXPECT_NEAR(FindValue(sc, "right_responsibility", NAN), sum / rows, 1e-12);
    EXPECT_EQ(FindValue(sc, "handed_over", NAN), first >= 0 ? 1.0 : 0.0);
    EXPECT_NEAR(FindValue(sc, "handover_delay", NAN), (first >= 0 ? first + 1 : m.steps) * env.dt,
                1e-12);
    EXPECT_EQ(FindValue(sc, "false_switches", NAN), switches);
    EXPECT_GE(FindValue(sc, "handover_delay", NAN), env.dt);
    EXPECT_LE(FindValue(sc, "handover_delay", NAN), env.trial_time + 1e-9);
    handed += first >= 0;
  }
  EXPECT_GT(handed, 0);  // the check above is not vacuous
}

// Without a switch schedule there is no handover to measure: a stationary
// run's trials carry none of the metrics (Figures 4-7 are unchanged).
TEST(MlqcOracleTest, StationaryRunsHaveNoHandoverMetrics) {
  PendulumOptions env;
  env.trial_time = 1.0;
  PendulumRun<MlqcAgent> run(env, MlqcOptions{}, 3);
  TrialMetrics m;
  run.RunTrial(&m);
  for (const char* name :
       {"right_responsibility", "handover_delay", "handed_over", "false_switches"}) {
    EXPECT_TRUE(std::isnan(FindValue(m.scalars, name, NAN))) << name;
  }
}

}  // namespace
}  // namespace mmrl::pendulum
