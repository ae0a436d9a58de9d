#include "core/pendulum/actor_critic.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"
#include "core/util/det_math.h"
#include "core/util/rng.h"
#include "tests/core/ulp_distance.h"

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

// The window kernels' AVX and SSE2 builds give the same bits (the run is a
// function of configuration and seed on any worker's CPU). On a CPU without
// AVX both runs take the SSE2 build.
TEST(ActorCriticTest, WideAndNarrowLanesGiveTheSameBits) {
  PendulumOptions env;
  env.trial_time = 5.0;
  PendulumRun<ActorCriticAgent> wide(env, ActorCriticOptions{}, 9);
  PendulumRun<ActorCriticAgent> narrow(env, ActorCriticOptions{}, 9);
  TrialMetrics mw, mn;
  for (int t = 0; t < 6; ++t) {
    ActorCriticAgent::AllowWideLanes(true);
    wide.RunTrial(&mw);
    ActorCriticAgent::AllowWideLanes(false);
    narrow.RunTrial(&mn);
    ASSERT_EQ(mw.reward, mn.reward) << "trial " << t + 1;
  }
  ActorCriticAgent::AllowWideLanes(true);
  std::vector<ModuleSnapshot> sw, sn;
  wide.Snapshot(&sw);
  narrow.Snapshot(&sn);
  ASSERT_EQ(sw.size(), sn.size());
  double max_w = 0;
  for (size_t i = 0; i < sw.size(); ++i) {
    EXPECT_EQ(sw[i].values, sn[i].values);
    for (double v : sw[i].values) max_w = std::max(max_w, std::abs(v));
  }
  EXPECT_GT(max_w, 0.0);  // the weights moved: the kernels did run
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

// A dense, literal implementation of SPEC 7 on the same 7 x 7 window: every
// Gaussian from its own exponential, the trace decayed and the critic updated
// over all 225 weights at every step.
class DenseActorCritic {
 public:
  DenseActorCritic(const ActorCriticOptions& o, uint64_t seed) : o_(o), rng_(seed) {
    w_.assign(225, 0.0);
    wa_.assign(225, 0.0);
    e_.assign(225, 0.0);
  }
  void BeginTrial() {
    std::fill(e_.begin(), e_.end(), 0.0);
    n_ = Normal();
  }
  double Normal() {  // the polar method, both variates of each pair in turn
    if (spare_) {
      spare_ = false;
      return v_;
    }
    for (;;) {
      const double u = 2.0 * rng_.Uniform() - 1.0, v = 2.0 * rng_.Uniform() - 1.0;
      const double s = u * u + v * v;
      if (s > 0 && s < 1) {
        const double f = std::sqrt(-2.0 * std::log(s) / s);
        v_ = v * f;
        spare_ = true;
        return u * f;
      }
    }
  }
  std::vector<double> Basis(const PendulumState& x) const {
    const double st = 2 * kPi / 15, sw = 2 * o_.omega_range / 14;
    const double w = std::clamp(x.omega, -o_.omega_range, o_.omega_range);
    const int it = static_cast<int>(std::lround((x.theta + kPi) / st));
    const int iw = static_cast<int>(std::lround((w + o_.omega_range) / sw));
    std::vector<double> b(225, 0.0);
    double sum = 0;
    for (int dt = -3; dt <= 3; ++dt) {
      for (int dw = -3; dw <= 3; ++dw) {
        const int jw = iw + dw;
        if (jw < 0 || jw >= 15) continue;
        const int jt = ((it + dt) % 15 + 15) % 15;
        const double zt = WrapAngle(x.theta - (-kPi + (it + dt) * st)) / st;
        const double zw = (w - (-o_.omega_range + jw * sw)) / sw;
        const double a = std::exp(-zt * zt - zw * zw);
        b[jt + 15 * jw] = a;
        sum += a;
      }
    }
    for (double& v : b) v /= sum;
    return b;
  }
  static double Dot(const std::vector<double>& w, const std::vector<double>& b) {
    double s = 0;
    for (size_t k = 0; k < w.size(); ++k) s += w[k] * b[k];
    return s;
  }
  double Value(const PendulumState& x) const { return Dot(w_, Basis(x)); }
  double Act(const PendulumState& x) {
    const double v = Value(x);
    const double sigma = o_.sigma0 * std::clamp((o_.v1 - v) / (o_.v1 - o_.v0), 0.0, 1.0);
    const double z = Dot(wa_, Basis(x)) + sigma * n_;
    return 5.0 * (2 / kPi) * std::atan(kPi * z / 2);
  }
  void Observe(const PendulumState& x, double r, const PendulumState& next) {
    const double dt = 0.01;
    const std::vector<double> b = Basis(x);
    const double delta = r + ((1 - dt / o_.tau) * Value(next) - Value(x)) / dt;
    for (size_t k = 0; k < 225; ++k) {
      e_[k] = (1 - dt / o_.kappa) * e_[k] + dt * b[k];
      w_[k] += o_.eta * delta * dt * e_[k];
      wa_[k] += o_.eta_actor * delta * n_ * dt * b[k];
    }
    const double decay = std::exp(-dt / o_.tau_n);
    n_ = decay * n_ + std::sqrt(1 - decay * decay) * Normal();
  }
  const std::vector<double>& w() const { return w_; }

 private:
  ActorCriticOptions o_;
  Rng rng_;
  std::vector<double> w_, wa_, e_;
  double n_ = 0, v_ = 0;
  bool spare_ = false;
};

TEST(ActorCriticTest, SparseLazyUpdateEqualsTheDenseAlgorithm) {
  // The agent's local trace with a global scale and lazily updated critic is
  // exact: fed the same states, rewards and noise it matches the dense
  // algorithm to rounding over three 20-s trials, through many
  // renormalisations of the trace scale and across trial starts.
  ActorCriticOptions o;
  PendulumOptions env_o;
  env_o.R = 0.05;
  PendulumEnv env(env_o, 7);
  ActorCriticAgent agent(o, TaskInfo{0.01, 5.0, 0.05, 1.0}, 3);
  DenseActorCritic dense(o, 3);
  double max_du = 0;
  for (int trial = 1; trial <= 3; ++trial) {
    env.Reset(trial);
    agent.BeginTrial(trial);
    dense.BeginTrial();
    for (int k = 0; k < 2000; ++k) {
      const PendulumState x = env.state();
      const double u = agent.Act(x);
      max_du = std::max(max_du, std::abs(u - dense.Act(x)));
      PendulumEnv::StartValues start;
      const PendulumState next = env.Step(u, &start);
      agent.Observe(x, u, start.thdd, start.reward, next);
      dense.Observe(x, start.reward, next);
    }
  }
  EXPECT_LT(max_du, 1e-8);
  std::vector<ModuleSnapshot> snaps;
  agent.Snapshot(3, &snaps);
  ASSERT_EQ(snaps[0].kind, "critic");
  double max_w = 0, max_dw = 0;
  for (size_t k = 0; k < 225; ++k) {
    max_w = std::max(max_w, std::abs(dense.w()[k]));
    max_dw = std::max(max_dw, std::abs(snaps[0].values[k] - dense.w()[k]));
  }
  EXPECT_GT(max_w, 0.1);  // the critic has learned something
  EXPECT_LT(max_dw, 1e-9 * std::max(1.0, max_w));
  for (const PendulumState x : {PendulumState{0.1, 0.2}, PendulumState{3.0, -2.0}}) {
    EXPECT_NEAR(agent.Value(x), dense.Value(x), 1e-9);
  }
}

TEST(ActorCriticTest, ActAfterObserveMatchesTheDenseAlgorithmAcrossWrapsEdgesAndJumps) {
  // Act's V(x') and A(x') come from Observe's pass at x' moved by the overlap
  // of the two windows (the th rows across the wrap at +-pi, the w columns
  // shifted either way and clamped at the grid's edge, windows apart): fed a
  // sequence that visits all of these, the torques match the dense algorithm.
  ActorCriticOptions o;
  ActorCriticAgent agent(o, TaskInfo{0.01, 5.0, 0.05, 1.0}, 5);
  DenseActorCritic dense(o, 5);
  agent.BeginTrial(1);
  dense.BeginTrial();
  double max_du = 0, max_u = 0;
  PendulumState x{3.0, 0.0};
  for (int k = 0; k < 3000; ++k) {
    // th across pi both ways (the rows' shift mod grid_theta small or near
    // it); w swept up and down past the clamp at +-5 pi / 4.
    const double dth = k % 400 < 200 ? 0.09 : -0.11;
    PendulumState next{WrapAngle(x.theta + dth), 5.0 * std::sin(0.011 * (k + 1))};
    if (k % 97 == 96) next.theta = WrapAngle(next.theta + 2.5);  // a jump: no overlap
    const double u = agent.Act(x);
    max_du = std::max(max_du, std::abs(u - dense.Act(x)));
    max_u = std::max(max_u, std::abs(u));
    const double r = std::sin(0.37 * k);
    agent.Observe(x, u, 0.0, r, next);
    dense.Observe(x, r, next);
    x = next;
  }
  EXPECT_GT(max_u, 0.5);  // the actor learned something
  EXPECT_LT(max_du, 1e-8);
}

TEST(ActorCriticTest, ActorAtanIsWithinTwoUlpOfDetAtan) {
  // 10^6 arguments over the squashing function's range (pi z / 2, z up to
  // ~1e3), every reduction interval of fdlibm's atan and its boundaries.
  Rng rng(11);
  int64_t worst = 0;
  double worst_x = 0;
  auto check = [&](double x) {
    const int64_t d = UlpDistance(ActorAtan(x), DetAtan(x));
    if (d > worst) {
      worst = d;
      worst_x = x;
    }
  };
  for (int i = 0; i < 1000000; ++i) {
    const double m = std::exp(12 * rng.Uniform() - 8);  // 3e-4 .. 5e1, log-uniform
    check(rng.Uniform() < 0.5 ? -m : m);
  }
  for (double b : {0.4375, 0.6875, 1.1875, 2.4375}) {
    for (double x : {std::nextafter(b, 0.0), b, std::nextafter(b, 10.0)}) {
      check(x);
      check(-x);
    }
  }
  for (double x : {0.0, 1e-300, 1e-10, 1.0, 1e10, 1e19, 1e20, 1e300}) check(x);
  // (Against glibc's atan on these arguments: ActorAtan 1 ulp, DetAtan 2.)
  EXPECT_LE(worst, 2) << "at x = " << worst_x;
  EXPECT_EQ(ActorAtan(0.0), 0.0);
  EXPECT_TRUE(std::isnan(ActorAtan(std::nan(""))));
  EXPECT_EQ(ActorAtan(-1e300), -DetAtan(1e300));
}

}  // namespace
}  // namespace mmrl::pendulum
