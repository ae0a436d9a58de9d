// Tests of core/pendulum/optimum.h: the dynamic-programming optimum of the
// swing-up task against closed forms (a free pendulum's own integral, the
// finite-horizon LQR value of the linearised top) and against a controller
// that any optimum must beat (SPEC 8's energy pumping with a PD hold).
#include "core/pendulum/optimum.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "core/pendulum/pendulum_env.h"

namespace mmrl::pendulum {
namespace {

PendulumOptions FixedStart(double theta, double omega, double trial_time) {
  PendulumOptions o;
  o.start_rule = StartRule::kFixed;
  o.start_theta = theta;
  o.start_omega = omega;
  o.trial_time = trial_time;
  return o;
}

// J of a torque law u(x) over one trial from the options' fixed start,
// summed as the run sums it (core/pendulum/pendulum_run.h: r at each step's
// start, times dt).
template <typename Law>
double TrialJ(const PendulumOptions& o, Law law, double* upright = nullptr) {
  PendulumEnv env(o, 1);
  env.Reset(1);
  double j = 0, up = 0;
  PendulumEnv::StartValues at;
  for (int k = 0; k < o.steps_per_trial(); ++k) {
    if (std::abs(WrapAngle(env.state().theta - kPi)) < kPi / 4) up += o.dt;
    env.Step(law(env.state(), env), &at);
    j += at.reward * o.dt;
  }
  if (upright) *upright = up;
  return j;
}

// With (almost) no torque to choose, the policy is fixed: the simulated J is
// the free pendulum's own integral, and the grid's value approximates it.
TEST(PendulumOptimumTest, FreeSwingValueIsItsOwnIntegral) {
  PendulumOptions o = FixedStart(1.0, 0.0, 4.0);
  o.t_max = 1e-12;
  o.R = 0;
  OptimumGrid g;
  g.theta_nodes = 192;
  g.omega_nodes = 193;
  g.torque_levels = 2;
  const OptimumResult r = SolveOptimum(o, 0, g);
  const double free = TrialJ(o, [](PendulumState, const PendulumEnv&) { return 0.0; });
  EXPECT_NEAR(r.j, free, 1e-9);
  // The grid's value: 40 stages of bilinear interpolation.
  EXPECT_NEAR(r.j_grid, free, 0.01 * std::abs(free));
  EXPECT_EQ(r.never_upright, 1);  // from 1 rad at rest it never reaches the top
}

// Near the top the task is the linear-quadratic one: d = th - pi,
// d'' = (m g l d - mu w + T) / (m l^2), r ~ 1 - d^2 / 2 - R T^2 / 2. Its
// finite-horizon optimum is J* = T_trial - x' P(0) x / 2 with the Riccati
// equation -P' = A'P + PA - P B B' P / R + Q, P(T_trial) = 0, Q = diag(1, 0)
// (Anderson & Moore, "Optimal Control: Linear Quadratic Methods", 1990, ch. 2).
double LqrJ(const PendulumOptions& o, double d0, double w0) {
  const double ml2 = o.m * o.l * o.l;
  Eigen::Matrix2d a;
  a << 0, 1, o.m * o.g * o.l / ml2, -o.mu / ml2;
  const Eigen::Vector2d b(0, 1 / ml2);
  const Eigen::Matrix2d q = Eigen::Vector2d(1, 0).asDiagonal();
  Eigen::Matrix2d p = Eigen::Matrix2d::Zero();
  const double h = 1e-4;
  auto pdot = [&](const Eigen::Matrix2d& x) {  // dP/d(time to go)
    return Eigen::Matrix2d(a.transpose() * x + x * a - x * b * b.transpose() * x / o.R + q);
  };
  for (double t = 0; t < o.trial_time; t += h) {  // RK4 in time to go
    const Eigen::Matrix2d k1 = pdot(p), k2 = pdot(p + h / 2 * k1), k3 = pdot(p + h / 2 * k2),
                          k4 = pdot(p + h * k3);
    p += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  const Eigen::Vector2d x(d0, w0);
  return o.trial_time - 0.5 * x.dot(p * x);
}

TEST(PendulumOptimumTest, LinearisedTopMatchesTheLqrValue) {
  const double d0 = 0.1;  // small: the LQR torque stays inside Tmax
  const PendulumOptions o = FixedStart(kPi + d0, 0.0, 2.0);
  OptimumGrid g;
  g.theta_nodes = 192;
  g.omega_nodes = 193;
  g.torque_levels = 41;
  const OptimumResult r = SolveOptimum(o, 0, g);
  const double lqr = LqrJ(o, d0, 0.0);
  // What the start costs against staying at the top for the whole trial:
  // 0.0331 for LQR, 0.0347 here (0.0365 with 21 torque levels, 0.0383 on
  // 128 nodes: it falls towards LQR as the grid is refined). The true problem
  // may do a little better than its linearisation (cos d > 1 - d^2 / 2), not
  // much at 0.1 rad.
  const double deficit = o.trial_time - r.j, lqr_deficit = o.trial_time - lqr;
  ASSERT_GT(lqr_deficit, 0);
  EXPECT_GT(deficit, 0.95 * lqr_deficit) << "J " << r.j << " LQR " << lqr;
  EXPECT_LT(deficit, 1.10 * lqr_deficit) << "J " << r.j << " LQR " << lqr;
  EXPECT_EQ(r.never_upright, 0);
  EXPECT_NEAR(r.upright_time, o.trial_time, 1e-9);
}

// SPEC 8's swing-up controller: pump energy at full torque, T = Tmax sign(w
// (E_top - E)), and hold with a PD law within 0.3 rad of the top.
double EnergyPumpTorque(PendulumState x, const PendulumEnv& env) {
  const PendulumOptions& o = env.options();
  const double ml2 = env.m() * env.l() * env.l(), mgl = env.m() * o.g * env.l();
  const double d = WrapAngle(x.theta - kPi);
  if (std::abs(d) < 0.3) return -(3 * mgl * d + 2 * std::sqrt(3 * mgl * ml2) * x.omega);
  const double e = 0.5 * ml2 * x.omega * x.omega - mgl * std::cos(x.theta);
  return (x.omega * (mgl - e) >= 0 ? 1 : -1) * o.t_max;
}

TEST(PendulumOptimumTest, BeatsEnergyPumpingOnTheShortPendulum) {
  PendulumOptions o;  // the Figure 7 task, cut to 6 s to keep the test short
  o.trial_time = 6;
  OptimumGrid g;
  g.starts = 4;
  const OptimumResult r = SolveOptimum(o, 0, g);
  double pump = 0, pump_upright = 0;
  for (int s = 0; s < g.starts; ++s) {  // the optimum's own start points
    PendulumOptions f = FixedStart((2.0 * (s + 0.5) / g.starts - 1) * o.start_range, 0, 6);
    double up = 0;
    pump += TrialJ(f, EnergyPumpTorque, &up) / g.starts;
    pump_upright += up / g.starts;
  }
  EXPECT_GT(pump_upright, 2.0) << "the heuristic should swing up: it is the yardstick";
  EXPECT_GE(r.j, pump) << "optimum J " << r.j << " vs energy pumping " << pump;
  EXPECT_GE(r.upright_time, pump_upright);
  EXPECT_EQ(r.never_upright, 0);
  EXPECT_LT(r.max_abs_omega, r.grid.omega_max);
}

TEST(PendulumOptimumTest, ConvergenceRefinesTheGrid) {
  PendulumOptions o;
  o.trial_time = 3;
  OptimumGrid g;
  g.theta_nodes = 48;
  g.omega_nodes = 49;
  g.starts = 2;
  const ConvergedOptimum c = SolveConverged(o, 0, g, 0.01, 3);
  EXPECT_GE(c.refinements, 2);
  EXPECT_LE(c.refinements, 3);
  EXPECT_GT(c.fine.grid.theta_nodes, c.coarse.grid.theta_nodes);
  EXPECT_EQ(c.fine.grid.torque_levels, 21);
  EXPECT_NEAR(c.relative_change, std::abs(c.fine.j - c.coarse.j) / std::abs(c.fine.j), 1e-12);
  EXPECT_EQ(c.converged, c.relative_change < 0.01);
}

TEST(PendulumOptimumTest, SecondConditionUsesTheSecondParameterSet) {
  PendulumOptions o;
  o.trial_time = 2;
  o.m2 = o.m;
  o.l2 = o.l;
  OptimumGrid g;
  g.theta_nodes = 32;
  g.omega_nodes = 33;
  g.starts = 2;
  const OptimumResult same = SolveOptimum(o, 1, g);
  EXPECT_EQ(same.j, SolveOptimum(o, 0, g).j);  // same parameters: the same bits
  o.l2 = 10;
  o.m2 = 0.2;
  EXPECT_NE(SolveOptimum(o, 1, g).j, same.j);
}

TEST(PendulumOptimumTest, CheckpointedBackwardPassGivesTheSameBits) {
  PendulumOptions o;
  o.trial_time = 3;  // 30 decisions: checkpoints every 6th stage when they must
  OptimumGrid g;
  g.theta_nodes = 24;
  g.omega_nodes = 25;
  g.starts = 3;
  const OptimumResult all = SolveOptimum(o, 0, g);  // 31 stages of 2.5 KB: kept
  g.max_stage_bytes = 0;                            // none fit: checkpoints
  const OptimumResult checkpointed = SolveOptimum(o, 0, g);
  EXPECT_EQ(all.j, checkpointed.j);
  EXPECT_EQ(all.j_grid, checkpointed.j_grid);
  EXPECT_EQ(all.upright_time, checkpointed.upright_time);
  EXPECT_EQ(all.time_to_upright, checkpointed.time_to_upright);
  EXPECT_EQ(all.max_abs_omega, checkpointed.max_abs_omega);
  EXPECT_TRUE(std::isfinite(all.j));
}

TEST(PendulumOptimumTest, HorizonsShareOneBackwardPassWithTheSameBits) {
  PendulumOptions o;
  OptimumGrid g;
  g.theta_nodes = 24;
  g.omega_nodes = 25;
  g.starts = 3;
  const std::vector<double> times = {2, 3.5, 1};
  for (const size_t budget : {OptimumGrid{}.max_stage_bytes, size_t{0}}) {  // shared, one each
    g.max_stage_bytes = budget;
    const std::vector<OptimumResult> shared = SolveOptimumHorizons(o, 0, g, times);
    ASSERT_EQ(shared.size(), times.size());
    for (size_t i = 0; i < times.size(); ++i) {
      o.trial_time = times[i];
      const OptimumResult alone = SolveOptimum(o, 0, g);
      EXPECT_EQ(shared[i].j, alone.j) << times[i];
      EXPECT_EQ(shared[i].j_grid, alone.j_grid) << times[i];
      EXPECT_EQ(shared[i].upright_time, alone.upright_time) << times[i];
      EXPECT_EQ(shared[i].time_to_upright, alone.time_to_upright) << times[i];
      EXPECT_EQ(shared[i].never_upright, alone.never_upright) << times[i];
      EXPECT_EQ(shared[i].max_abs_omega, alone.max_abs_omega) << times[i];
    }
    EXPECT_NE(shared[0].j, shared[1].j);  // the horizons differ
  }
  EXPECT_TRUE(SolveOptimumHorizons(o, 0, g, {}).empty());
}

}  // namespace
}  // namespace mmrl::pendulum
