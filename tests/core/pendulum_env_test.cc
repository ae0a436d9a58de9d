#include "core/pendulum/pendulum_env.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"

namespace mmrl::pendulum {
namespace {

constexpr double kEnergyTol = 1e-5;  // SPEC 8: |E(t) - E(0)| over 20 s, mu = 0, T = 0

PendulumOptions Frictionless() {
  PendulumOptions o;
  o.mu = 0;
  o.start_rule = StartRule::kFixed;
  return o;
}

TEST(PendulumEnvTest, ConservesEnergyWithoutFrictionOrTorque) {
  for (const auto& [th, w] : {std::pair{kPi / 4, 0.0}, {3.0, 0.0}, {0.0, 6.0}}) {
    PendulumOptions o = Frictionless();
    o.start_theta = th;
    o.start_omega = w;
    PendulumEnv env(o, 1);
    env.Reset(1);
    const double e0 = env.Energy();
    double worst = 0;
    for (int k = 0; k < o.steps_per_trial(); ++k) {
      env.Step(0.0);
      worst = std::max(worst, std::abs(env.Energy() - e0));
    }
    EXPECT_LT(worst, kEnergyTol) << "start (" << th << ", " << w << ")";
  }
}

TEST(PendulumEnvTest, SmallAnglePeriodMatchesLinearTheory) {
  for (double l : {1.0, 10.0}) {
    PendulumOptions o = Frictionless();
    o.l = l;
    o.start_theta = 0.01;
    o.start_omega = 0;
    PendulumEnv env(o, 1);
    env.Reset(1);
    // Time between successive upward zero crossings of theta (interpolated).
    std::vector<double> crossings;
    double prev = env.state().theta;
    for (int k = 1; k <= 10000 && crossings.size() < 3; ++k) {
      const double th = env.Step(0.0).theta;
      if (prev < 0 && th >= 0) crossings.push_back((k - 1 + (-prev) / (th - prev)) * o.dt);
      prev = th;
    }
    ASSERT_EQ(crossings.size(), 3u);
    const double period = (crossings[2] - crossings[0]) / 2;
    const double expected = 2 * kPi * std::sqrt(l / o.g);
    EXPECT_NEAR(period / expected, 1.0, 0.005) << "l = " << l;
  }
}

TEST(PendulumEnvTest, TorqueIsClippedAndRewardIsEq47) {
  PendulumOptions o;
  o.start_rule = StartRule::kFixed;
  o.start_theta = 1.0;
  o.start_omega = 0.5;
  PendulumEnv env(o, 1);
  env.Reset(1);
  EXPECT_DOUBLE_EQ(env.Acceleration(1.0, 0.5, 100.0), env.Acceleration(1.0, 0.5, 5.0));
  EXPECT_NEAR(env.Acceleration(1.0, 0.5, 2.0), -9.8 * std::sin(1.0) - 0.05 + 2.0, 1e-14);
  EXPECT_NEAR(env.Reward(3.0), -std::cos(1.0) - 0.5 * 0.1 * 9.0, 1e-15);
  EXPECT_NEAR(env.Reward(-30.0), -std::cos(1.0) - 0.5 * 0.1 * 25.0, 1e-15);
}

TEST(PendulumEnvTest, ThetaStaysWrapped) {
  PendulumOptions o = Frictionless();
  o.start_theta = 0;
  o.start_omega = 12;  // spins
  PendulumEnv env(o, 1);
  env.Reset(1);
  for (int k = 0; k < 2000; ++k) {
    const PendulumState x = env.Step(0.0);
    ASSERT_GT(x.theta, -kPi);
    ASSERT_LE(x.theta, kPi);
  }
  EXPECT_GT(env.unwrapped_theta(), 4 * kPi);
  EXPECT_EQ(WrapAngle(-kPi), kPi);
  EXPECT_NEAR(WrapAngle(7.0), 7.0 - 2 * kPi, 1e-15);
}

TEST(PendulumEnvTest, NonStationaryScheduleAlternatesAfterSwitch) {
  PendulumOptions o;
  o.switch_trial = 50;
  PendulumEnv env(o, 1);
  for (int t = 1; t <= 50; ++t) {
    env.Reset(t);
    ASSERT_EQ(env.condition(), 0) << t;
  }
  env.Reset(51);
  EXPECT_EQ(env.condition(), 1);
  EXPECT_EQ(env.m(), 0.2);
  EXPECT_EQ(env.l(), 10.0);
  // The long pendulum: thdd = -0.98 sin th - 0.005 w + 0.05 T (SPEC 4).
  EXPECT_NEAR(env.Acceleration(0.5, 1.0, 1.0), -0.98 * std::sin(0.5) - 0.005 + 0.05, 1e-14);
  env.Reset(52);
  EXPECT_EQ(env.condition(), 0);
  env.Reset(53);
  EXPECT_EQ(env.condition(), 1);
}

TEST(PendulumEnvTest, StartsAreSmallAnglesAndSeeded) {
  PendulumOptions o;
  PendulumEnv a(o, 7), b(o, 7);
  for (int t = 1; t <= 100; ++t) {
    const PendulumState x = a.Reset(t);
    EXPECT_EQ(x.theta, b.Reset(t).theta);
    EXPECT_LE(std::abs(x.theta), kPi / 4);
    EXPECT_EQ(x.omega, 0.0);
  }
}

TEST(PendulumEnvTest, ValidateRejectsBadOptions) {
  PendulumOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.dt = 0;
  EXPECT_NE(o.Validate(), "");
  o = {};
  o.t_max = -1;
  EXPECT_NE(o.Validate(), "");
}

// Records what PendulumRun shows an agent at each step (a constant torque).
struct RecordingAgent {
  struct Options {
    std::string Validate() const { return ""; }
    static constexpr auto Params() { return std::tuple{}; }
  };
  RecordingAgent(const Options&, const TaskInfo&, uint64_t) {}
  void BeginTrial(int) {}
  double Act(const PendulumState&) { return 2.0; }
  void Observe(const PendulumState& x, double u, double thdd, double r, const PendulumState& next) {
    seen.push_back({x, next, u, thdd, r});
  }
  void EndTrial(double) {}
  int num_modules() const { return 0; }
  std::span<const double> responsibilities() const { return {}; }
  void TrialScalars(std::vector<NamedValue>*) const {}
  void ModuleScalars(int, std::vector<NamedValue>*) const {}
  std::vector<SnapshotKind> snapshot_kinds() const { return {}; }
  void Snapshot(int, std::vector<ModuleSnapshot>*) const {}
  struct Step {
    PendulumState x, next;
    double u, thdd, r;
  };
  std::vector<Step> seen;
};

TEST(PendulumEnvTest, ObservedDerivativeIsTrueByDefaultOrTheFiniteDifference) {
  PendulumOptions o;
  o.trial_time = 3.0;
  PendulumEnv ref(o, 0);
  ref.Reset(1);
  // Default (SPEC 4 [A]): f_w(x, u) at the start of the step, and r(x, u) of eq 47.
  PendulumRun<RecordingAgent> run(o, {}, 5);
  TrialMetrics m;
  run.RunTrial(&m);
  const auto& seen = run.agent().seen;
  ASSERT_EQ(seen.size(), 300u);
  for (const auto& s : seen) {
    EXPECT_EQ(s.thdd, ref.Acceleration(s.x.theta, s.x.omega, s.u));
    EXPECT_DOUBLE_EQ(s.r, -std::cos(s.x.theta) - 0.5 * o.R * s.u * s.u);
  }
  // The option: (w(t + dt) - w(t)) / dt, which differs from f_w(x, u) by about
  // dt/2 times the jerk (the mean acceleration over the step).
  o.observed_derivative = ObservedDerivative::kFiniteDifference;
  PendulumRun<RecordingAgent> fd(o, {}, 5);
  fd.RunTrial(&m);
  double max_diff = 0;
  for (size_t k = 0; k < fd.agent().seen.size(); ++k) {
    const auto& s = fd.agent().seen[k];
    EXPECT_EQ(s.x.theta, seen[k].x.theta);  // same trajectory: the agent is open loop
    EXPECT_EQ(s.thdd, (s.next.omega - s.x.omega) / o.dt);
    const double jerk = -9.8 * std::cos(s.x.theta) * s.x.omega - 0.1 * seen[k].thdd;
    EXPECT_NEAR(s.thdd, seen[k].thdd + 0.5 * o.dt * jerk, 1e-3);
    max_diff = std::max(max_diff, std::abs(s.thdd - seen[k].thdd));
  }
  EXPECT_GT(max_diff, 1e-3);  // it is a different observation
}

}  // namespace
}  // namespace mmrl::pendulum
