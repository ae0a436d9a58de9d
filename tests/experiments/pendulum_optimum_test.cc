// The pendulum tasks' limits (core/pendulum/optimum.h) on the paper's
// settings: what the best controller reaches, against SPEC 8's "Physics,
// measured" (an energy-pumping controller swings the long pendulum {0.2, 10}
// up in 7-14 s and keeps it up 16-18 s of a 40-s trial; the short one needs
// ~2 s). A long pendulum that no learner swings up is then a limit of the
// learner, not of the task.
#include <gtest/gtest.h>

#include "core/pendulum/optimum.h"

namespace mmrl::pendulum {
namespace {

TEST(PendulumOptimumExperiment, TheLongPendulumCanBeSwungUpAndHeld) {
  PendulumOptions o;  // the Figure 8 task, R = 0.1 (SPEC 4)
  o.trial_time = 40;
  o.switch_trial = 50;
  // One grid: its J is that of a policy simulated in the task's integrator,
  // a lower bound whatever the grid (`mmrl optimum --experiment pendulum --set
  // switch_trial=50 --set trial_time=40 --set preset=paper` converges it:
  // 11.94 on 324 x 329 nodes, 0.6% above 216 x 219).
  OptimumGrid g;
  g.theta_nodes = 144;
  g.omega_nodes = 145;
  g.torque_levels = 21;
  const OptimumResult r = SolveOptimum(o, 1, g);
  EXPECT_EQ(r.never_upright, 0);
  EXPECT_LE(r.time_to_upright, 14.0);  // no later than the energy pump's worst
  EXPECT_GE(r.upright_time, 18.0);     // at least the energy pump's best
  EXPECT_GT(r.j, 0.0);                 // more time up than down, costs included
  EXPECT_LT(r.max_abs_omega, r.grid.omega_max);
}

TEST(PendulumOptimumExperiment, TheShortPendulumIsUpWithinAboutTwoSeconds) {
  PendulumOptions o;  // the Figure 7 task
  const ConvergedOptimum c = SolveConverged(o, 0, {}, 0.01, 3);
  const OptimumResult& r = c.fine;
  EXPECT_TRUE(c.converged) << "J changed " << c.relative_change;
  EXPECT_EQ(r.never_upright, 0);
  EXPECT_LT(r.time_to_upright, 2.5);
  EXPECT_GT(r.upright_share, 0.85);
  // J <= the whole trial at the top, which no start at the bottom half reaches.
  EXPECT_LT(r.j, o.trial_time - 2.0);
}

}  // namespace
}  // namespace mmrl::pendulum
