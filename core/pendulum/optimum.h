// The best a controller can do on the pendulum swing-up task: the dash-dotted
// line of Figures 7 and 8 that the paper does not draw (SPEC 4, eq 47).
//
// The problem: maximise the trial's J = integral of r dt over [0, trial_time],
// r = -cos th - R T^2 / 2 (eq 47), |T| <= Tmax, under the task's dynamics (RK4
// with step dt, PendulumEnv::Step) from the task's start distribution;
// undiscounted, finite horizon, the quantity Figures 7 and 8 score.
//
// Method: finite-horizon dynamic programming (Bellman 1957) by backward
// induction on a (th, w) grid, the value interpolated bilinearly between nodes
// (a semi-Lagrangian scheme, which converges to the value of the continuous
// problem as the grid is refined: Kushner & Dupuis 2001, "Numerical Methods for
// Stochastic Control Problems in Continuous Time", ch. 5). The policy class
// [A]: the torque is one of `torque_levels` values evenly spaced over
// [-Tmax, Tmax], held for `hold_steps` integration steps (0.1 s by default).
//
// The grid value is an approximation. What is reported as the optimum is what
// the greedy policy of that value achieves when simulated in the task's own
// integrator (a one-step lookahead from the true state at every decision): a J
// that a controller really reaches, hence a lower bound on the true optimum,
// tight as the grid is refined. SolveConverged refines the grid until that J
// changes by less than a tolerance (1%).
//
// Pure functions of their arguments (core's deterministic sin/cos):
// thread-safe, bit-reproducible.
#pragma once

#include <cstddef>
#include <vector>

#include "core/pendulum/pendulum_env.h"

namespace mmrl::pendulum {

struct OptimumGrid {
  int theta_nodes = 96;    // over the circle, spacing 2 pi / theta_nodes
  int omega_nodes = 97;    // over [-omega_max, omega_max], both ends included
  double omega_max = 0;    // rad/s; 0: 3 sqrt(g / l) [A], 1.5x the speed at the
                           // bottom of a pendulum with just the energy to reach
                           // the top; speeds beyond it are clamped to it
  int torque_levels = 11;  // >= 2, both limits included
  int hold_steps = 10;     // integration steps per decision, >= 1
  int model_steps = 2;     // RK4 steps of the grid's model of one decision [A],
                           // 1..hold_steps (the simulation uses the task's dt)
  int starts = 16;         // midpoint-rule points of th0 ~ U[-range, range]
                           // (SMALL_ANGLE); FIXED uses its one start
  // Memory for the backward pass's values: every stage is kept when they fit
  // (one backward pass), else every sqrt(K)-th stage is kept and the rest are
  // recomputed from them (a second backward pass, ~K / sqrt(K) + sqrt(K)
  // stages held). Either way the same bits: a stage is a pure function of the
  // next one.
  size_t max_stage_bytes = size_t{96} << 20;
};

struct OptimumResult {
  double j = 0;                // mean J of the greedy policy over the starts
  double j_grid = 0;           // mean grid value at the starts (the approximation)
  double time_to_upright = 0;  // mean s until |wrap(th - pi)| < pi/4 first holds;
                               // trial_time for a start that never gets there
  int never_upright = 0;       // starts that never get there
  double upright_time = 0;     // mean s with |wrap(th - pi)| < pi/4 (SPEC 8's t_up)
  double upright_share = 0;    // upright_time / trial_time
  double max_abs_omega = 0;    // over the simulated trials; below omega_max
                               // unless the grid's speed range was too small
  OptimumGrid grid;            // as used (omega_max filled in)
};

// The optimum of one parameter set of the task: condition 0 is {m, l}, 1 is
// {m2, l2} (the Figure 8 schedule is ignored: one condition, every trial).
// trial_time / dt must be a multiple of hold_steps (the horizon is cut to the
// last whole decision otherwise). The options and grid must be valid
// (PendulumOptions::Validate; positive grid sizes).
OptimumResult SolveOptimum(const PendulumOptions& task, int condition, const OptimumGrid& grid);

// SolveOptimum of the task at each of `trial_times` (in that order), the same
// bits, with one backward pass for all of them when the longest's stages fit
// in grid.max_stage_bytes (a finite-horizon value depends only on the stages
// to go: the shorter trials read the last stages of the longest's pass);
// else one solve each.
std::vector<OptimumResult> SolveOptimumHorizons(const PendulumOptions& task, int condition,
                                                const OptimumGrid& grid,
                                                const std::vector<double>& trial_times);

struct ConvergedOptimum {
  OptimumResult coarse;    // the grid before the last refinement
  OptimumResult fine;      // the reported optimum
  double relative_change;  // |fine.j - coarse.j| / max(|fine.j|, 1e-9)
  bool converged;          // relative_change < tolerance
  int refinements;         // grids solved, >= 2
};

// Solves on `start` and then on grids with 1.5x the nodes per axis (and the
// torque levels doubled once) until J changes by less than `tolerance`
// (relative), or max_grids grids were solved.
ConvergedOptimum SolveConverged(const PendulumOptions& task, int condition,
                                const OptimumGrid& start = {}, double tolerance = 0.01,
                                int max_grids = 4);

}  // namespace mmrl::pendulum
