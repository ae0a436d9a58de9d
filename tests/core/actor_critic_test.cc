#include "core/pendulum/actor_critic.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"

namespace mmrl::pendulum {
namespace {

TEST(ActorCriticTest, TorqueIsBoundedAndZeroWithoutLearningOrNoise) {
  ActorCriticOptions o;
  o.sigma0 = 0;
  ActorCriticAgent agent(o, TaskInfo{}, 1);
  agent.BeginTrial(1);
  EXPECT_EQ(agent.Act({0.3, 1.0}), 0.0);  // A(x) = 0 and no noise
  o.sigma0 = 1e6;                         // saturating noise: |u| stays below Tmax
  ActorCriticAgent noisy(o, TaskInfo{}, 1);
  noisy.BeginTrial(1);
  for (int k = 0; k < 100; ++k) {
    const double u = noisy.Act({0.3, 1.0});
    EXPECT_LE(std::abs(u), 5.0);
  }
}

TEST(ActorCriticTest, CriticLearnsThePositiveTdError) {
  // A constant reward of +1 in one state: delta > 0 raises V there and, through
  // the normalised basis, nowhere far away.
  ActorCriticOptions o;
  o.sigma0 = 0;
  ActorCriticAgent agent(o, TaskInfo{}, 1);
  agent.BeginTrial(1);
  const PendulumState x{0.5, 0.0};
  for (int k = 0; k < 200; ++k) {
    agent.Act(x);
    agent.Observe(x, 0.0, 0.0, 1.0, x);
  }
  const double v1 = agent.Value(x);
  EXPECT_GT(v1, 0.0);
  for (int k = 0; k < 2000; ++k) {
    agent.Act(x);
    agent.Observe(x, 0.0, 0.0, 1.0, x);
  }
  // V climbs towards the fixed point of delta = 0, V = tau r = 1, and stays below it.
  EXPECT_GT(agent.Value(x), v1);
  EXPECT_LT(agent.Value(x), 1.0 + 1e-9);
  EXPECT_NEAR(agent.Value({0.5 + kPi, 3.0}), 0.0, 1e-9);
  // The periodic angle: th and th + 2 pi are the same state.
  EXPECT_NEAR(agent.Value({WrapAngle(0.5 + 2 * kPi), 0.0}), agent.Value(x), 1e-12);
}

TEST(ActorCriticTest, RunsAreDeterministicAndNonModular) {
  PendulumOptions env;
  env.trial_time = 2.0;
  PendulumRun<ActorCriticAgent> a(env, ActorCriticOptions{}, 4), b(env, ActorCriticOptions{}, 4);
  TrialMetrics ma, mb;
  for (int t = 0; t < 3; ++t) {
    a.RunTrial(&ma);
    b.RunTrial(&mb);
    ASSERT_EQ(ma.reward, mb.reward);
  }
  EXPECT_TRUE(ma.responsibility.empty());
  EXPECT_EQ(a.num_modules(), 0);
  std::vector<ModuleSnapshot> snaps;
  a.Snapshot(&snaps);
  ASSERT_EQ(snaps.size(), 2u);
  EXPECT_EQ(snaps[0].values.size(), 225u);
}

}  // namespace
}  // namespace mmrl::pendulum
