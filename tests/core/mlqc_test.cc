#include "core/pendulum/mlqc.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <numeric>

#include <gtest/gtest.h>

#include "core/pendulum/pendulum_run.h"

namespace mmrl::pendulum {
namespace {

using W7 = Eigen::Matrix<double, 7, 1>;

// exact_init (SPEC 8, Fig. 5): SPEC 5.7's local models of the task, bottom
// then top; the reward models are -cos th to second order around each.
TEST(MlqcTest, ExactInitStartsFromTheLocalModels) {
  MlqcOptions o;
  o.exact_init = true;
  PendulumOptions env;
  env.m = 0.5;
  env.l = 2.0;
  MlqcAgent agent(o, TaskInfoOf(env), 7);
  const double ml2 = env.m * env.l * env.l;
  for (int i = 0; i < 2; ++i) {
    const double sign = i == 0 ? -1 : 1;
    EXPECT_DOUBLE_EQ(agent.module(i).theta_c, i == 0 ? 0.0 : kPi);
    EXPECT_DOUBLE_EQ(agent.module(i).c(0), agent.module(i).theta_c);
    EXPECT_DOUBLE_EQ(agent.a21(i), sign * env.g / env.l);
    EXPECT_DOUBLE_EQ(agent.a22(i), -env.mu / ml2);
    EXPECT_DOUBLE_EQ(agent.b(i), 1 / ml2);
    EXPECT_DOUBLE_EQ(agent.k(i), 0.0);
    EXPECT_DOUBLE_EQ(agent.Q(i)(0, 0), sign);  // Q = diag(-1, 0) bottom, diag(1, 0) top
    EXPECT_DOUBLE_EQ(agent.Q(i)(1, 1), 0.0);
    // Near its centre the module's prediction matches the pendulum and eq 47.
    const double th = agent.module(i).theta_c + 0.01;
    const double true_thdd = (-env.m * env.g * env.l * std::sin(th) - env.mu * 0.2 + 0.3) / ml2;
    EXPECT_NEAR(agent.PredictAccel(i, th, 0.2, 0.3), true_thdd, 1e-4);
    EXPECT_NEAR(agent.PredictReward(i, th, 0.0, 0.0), -std::cos(th), 1e-8);
  }
  // Off by default: random a21 (SPEC 5.2).
  MlqcAgent random(MlqcOptions{}, TaskInfoOf(env), 7);
  EXPECT_NE(random.a21(0), -env.g / env.l);
}

TEST(MlqcTest, ResponsibilitiesNormaliseAndFollowEq21) {
  MlqcOptions o;
  o.modules = 2;
  MlqcAgent agent(o, TaskInfo{}, 1);
  agent.set_centre(0, 0.0);
  agent.set_centre(1, 1.0);
  agent.set_sigma(0.5);
  double lambda[2];
  // Equidistant from both centres, equal errors: 1/2 each.
  agent.Responsibilities({0.5, 0.0}, lambda);
  EXPECT_NEAR(lambda[0], 0.5, 1e-15);
  EXPECT_NEAR(lambda[1], 0.5, 1e-15);
  // E_1 - E_0 = 2 sigma^2 ln 3 gives odds 3:1.
  agent.set_error(1, 2 * 0.25 * std::log(3.0));
  agent.Responsibilities({0.5, 0.0}, lambda);
  EXPECT_NEAR(lambda[0], 0.75, 1e-12);
  EXPECT_NEAR(lambda[1], 0.25, 1e-12);
  // Spatial prior alone (eq 28, angle only, M = 0.25): at th = 0 the log odds are 1/(2 * 0.25).
  agent.set_error(1, 0.0);
  agent.Responsibilities({0.0, 3.0}, lambda);
  EXPECT_NEAR(lambda[0] / lambda[1], std::exp(2.0), 1e-9);
  // Wrapped angle: th = pi - 0.1 is 0.1 + (pi - 1) ... closer to 1 than to 0 both ways.
  agent.set_centre(0, kPi - 0.05);
  agent.set_centre(1, -kPi + 0.05);
  agent.Responsibilities({kPi, 0.0}, lambda);
  EXPECT_NEAR(lambda[0], 0.5, 1e-12);
  // A diverging model's huge error gives 0, not NaN.
  agent.set_error(0, 1e300);
  agent.Responsibilities({kPi, 0.0}, lambda);
  EXPECT_EQ(lambda[0], 0.0);
  EXPECT_EQ(lambda[1], 1.0);
}

TEST(MlqcTest, AnnealingFollowsEq48) {
  MlqcOptions o;
  o.modules = 1;
  MlqcAgent agent(o, TaskInfo{}, 1);
  agent.set_frozen(true);
  agent.SetModel(0, 0.0, -9.8, -0.1, 1.0, 0.0, W7::Zero());
  agent.BeginTrial(1);
  // Two steps with prediction errors 1 and 3: E_k = mean |error| = 2.
  const double pred = agent.PredictAccel(0, 0.1, 0.0, 0.0);
  agent.Observe({0.1, 0.0}, 0.0, pred + 1.0, 0.0);
  agent.Observe({0.1, 0.0}, 0.0, pred - 3.0, 0.0);
  agent.EndTrial(0.0);
  EXPECT_NEAR(agent.sigma(), 0.25 * 2 * 2.0 + 0.75 * 4.0, 1e-12);
}

TEST(MlqcTest, ExactlyFittedModuleLearnsTheLinearisation) {
  MlqcOptions o;
  o.modules = 1;
  o.dyn_rule = LearningRule::kRls;
  o.init_cov = 1e8;  // a negligible prior: the fit is the least-squares one
  o.learn_b = true;
  TaskInfo task;
  MlqcAgent agent(o, task, 1);
  const double th0 = 2.0;
  agent.SetModel(0, th0, 0.0, 0.0, 0.5, 0.0, W7::Zero());
  PendulumOptions po;
  PendulumEnv env(po, 1);
  env.Reset(1);
  Rng rng(5);
  for (int k = 0; k < 20000; ++k) {
    const double th = th0 + 0.02 * (2 * rng.Uniform() - 1);
    const double w = 0.02 * (2 * rng.Uniform() - 1);
    const double t = 4 * rng.Uniform() - 2;
    agent.Observe({th, w}, t, env.Acceleration(th, w, t), 0.0);
  }
  // thdd = -9.8 sin th - 0.1 w + T, linearised at th0.
  EXPECT_NEAR(agent.a21(0), -9.8 * std::cos(th0), 2e-3);
  EXPECT_NEAR(agent.a22(0), -0.1, 1e-3);
  EXPECT_NEAR(agent.b(0), 1.0, 1e-4);  // batch least squares on the same data: 1.00001
  EXPECT_NEAR(agent.k(0), -9.8 * std::sin(th0), 1e-3);
}

TEST(MlqcTest, RecentringPreservesPredictions) {
  MlqcOptions o;
  o.modules = 1;
  o.learn_r = true;
  MlqcAgent agent(o, TaskInfo{}, 1);
  W7 w;
  w << 0.3, -0.2, 0.1, 0.4, -0.05, 0.02, -0.06;
  agent.SetModel(0, 0.5, -7.0, 0.2, 1.2, 0.3, w);
  const double before_a = agent.PredictAccel(0, 0.9, 0.4, 1.5);
  const double before_r = agent.PredictReward(0, 0.9, 0.4, 1.5);
  agent.set_centre(0, 0.8);
  agent.BeginTrial(1);  // re-centres to 0.8
  EXPECT_NEAR(agent.module(0).theta_c, 0.8, 1e-15);
  EXPECT_NEAR(agent.PredictAccel(0, 0.9, 0.4, 1.5), before_a, 1e-12);
  EXPECT_NEAR(agent.PredictReward(0, 0.9, 0.4, 1.5), before_r, 1e-12);
  EXPECT_NEAR(agent.k(0), 0.3 + (-7.0) * 0.3, 1e-12);
}

TEST(MlqcTest, ExactTopModuleGivesTheOracleLqr) {
  MlqcOptions o;
  o.modules = 1;
  o.tau = 1.0;
  MlqcAgent agent(o, TaskInfo{}, 1);
  W7 w;
  w << 1, 0, 0, -0.5, 0, 0, -0.05;  // r = cos t ~ 1 - t^2/2 around the top
  agent.set_frozen(true);
  agent.SetModel(0, kPi, 9.8, -0.1, 1.0, 0.0, w);
  agent.set_centre(0, kPi);
  agent.BeginTrial(1);
  ASSERT_TRUE(agent.module(0).ctrl_valid);
  EXPECT_NEAR(agent.module(0).P(0, 1), 1.6891, 1e-3);
  // u = -K x with K = (16.8909, 5.2431), from th = pi + 0.1 at rest.
  EXPECT_NEAR(agent.Act({WrapAngle(kPi + 0.1), 0.0}), -1.68909, 1e-3);
}

TEST(MlqcTest, RunsAreDeterministic) {
  PendulumOptions env;
  env.trial_time = 2.0;
  MlqcOptions o;
  PendulumRun<MlqcAgent> a(env, o, 9), b(env, o, 9);
  TrialMetrics ma, mb;
  for (int t = 0; t < 5; ++t) {
    a.RunTrial(&ma);
    b.RunTrial(&mb);
    ASSERT_EQ(ma.reward, mb.reward);
    ASSERT_EQ(ma.responsibility, mb.responsibility);
  }
  EXPECT_NEAR(std::accumulate(ma.responsibility.begin(), ma.responsibility.end(), 0.0), 1.0, 1e-12);
  EXPECT_EQ(ma.module_scalars.size(), 2u);
  EXPECT_GT(FindValue(ma.scalars, "sigma", -1), 0);
}

// Observe reuses what Act computed at the same state (local angles, wrapped
// offsets, eq 28's prior): a run whose cache is dropped between every Act and
// Observe (set_centre to the centre it has) computes the same bits. With the
// full prior (prior_angle_only = false) and 4 modules, over trials that learn.
TEST(MlqcTest, ObserveReusingActsValuesChangesNoBit) {
  PendulumOptions env_options;
  env_options.trial_time = 3.0;
  for (const bool angle_only : {true, false}) {
    MlqcOptions o;
    o.modules = 4;
    o.prior_angle_only = angle_only;
    MlqcAgent cached(o, TaskInfoOf(env_options), 5), fresh(o, TaskInfoOf(env_options), 5);
    PendulumEnv env_a(env_options, 6), env_b(env_options, 6);
    for (int trial = 1; trial <= 8; ++trial) {
      env_a.Reset(trial);
      env_b.Reset(trial);
      cached.BeginTrial(trial);
      fresh.BeginTrial(trial);
      for (int k = 0; k < env_options.steps_per_trial(); ++k) {
        const PendulumState xa = env_a.state(), xb = env_b.state();
        const double ua = env_a.Clip(cached.Act(xa)), ub = env_b.Clip(fresh.Act(xb));
        ASSERT_EQ(std::bit_cast<uint64_t>(ua), std::bit_cast<uint64_t>(ub)) << trial << " " << k;
        for (int i = 0; i < o.modules; ++i) fresh.set_centre(i, fresh.module(i).c(0));
        PendulumEnv::StartValues sa, sb;
        env_a.Step(ua, &sa);
        env_b.Step(ub, &sb);
        cached.Observe(xa, ua, sa.thdd, sa.reward);
        fresh.Observe(xb, ub, sb.thdd, sb.reward);
        for (int i = 0; i < o.modules; ++i) {
          ASSERT_EQ(std::bit_cast<uint64_t>(cached.responsibilities()[i]),
                    std::bit_cast<uint64_t>(fresh.responsibilities()[i]));
          ASSERT_EQ(std::bit_cast<uint64_t>(cached.module(i).M(0, 1)),
                    std::bit_cast<uint64_t>(fresh.module(i).M(0, 1)));
          ASSERT_EQ(std::bit_cast<uint64_t>(cached.a21(i)), std::bit_cast<uint64_t>(fresh.a21(i)));
        }
      }
      cached.EndTrial(0);
      fresh.EndTrial(0);
    }
  }
}

TEST(MlqcTest, TracesOnlyForRequestedTrials) {
  PendulumOptions env;
  env.trial_time = 1.0;
  PendulumRun<MlqcAgent> run(env, MlqcOptions{}, 3, {2});
  TrialMetrics m;
  run.RunTrial(&m);
  EXPECT_TRUE(m.trace.empty());
  run.RunTrial(&m);
  ASSERT_EQ(m.trace_columns.size(), 6u);
  EXPECT_EQ(m.trace.size(), 100u * 6u);
  run.RunTrial(&m);
  EXPECT_TRUE(m.trace.empty());
  std::vector<ModuleSnapshot> snaps;
  run.Snapshot(&snaps);
  ASSERT_EQ(snaps.size(), 2u);
  EXPECT_TRUE(MlqcModelView::Is(snaps[0]));
  EXPECT_EQ(snaps[0].values.size(), 23u);
}

TEST(MlqcTest, PresetsValidate) {
  EXPECT_EQ(B1Options().Validate(), "");
  EXPECT_EQ(B0Options().Validate(), "");
  EXPECT_EQ(PaperOptions().Validate(), "");
  EXPECT_EQ(PaperOptions().dyn_rule, LearningRule::kRlsForget);
  EXPECT_EQ(B2Options().Validate(), "");
  EXPECT_EQ(B2Options().dyn_rule, LearningRule::kRlsForget);
  EXPECT_EQ(B2Options().tau_p, 0.05);
  EXPECT_EQ(B2Options().init_m_theta, B1Options().init_m_theta);
  MlqcOptions bad;
  bad.modules = 0;
  EXPECT_NE(bad.Validate(), "");
}

}  // namespace
}  // namespace mmrl::pendulum
