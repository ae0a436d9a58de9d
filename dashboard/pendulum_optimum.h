// The pendulum tasks' optimum (core/pendulum/optimum.h) as the report shows it:
// the dash-dotted lines of Figures 7 and 8 and the context of their scorecard
// rows, for the environment in a run's stored configuration (so that a user's
// sweep with another mass, length, R or Tmax gets its own optimum).
//
// The report solves one grid of ReportData::optimum_nodes nodes per axis, not
// the converging series of `mmrl optimum --experiment pendulum`: its J is that
// of a policy simulated in the task's integrator, so a lower bound whatever the
// grid; on 216 nodes and 11 torque levels it is within about 1% of the
// converged values on the paper's tasks (short pendulum, 20 s, R = 0.05: 16.09
// vs 16.13; long, 40 s: 16.75 vs 16.81). Each (environment, condition) is
// solved once per process, the missing ones in parallel.
//
// Thread safety: all functions may be called from any thread.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/pendulum/optimum.h"
#include "dashboard/report_data.h"

namespace mmrl::dashboard {

// Longest trial (s) whose optimum the report solves: ten times the paper's
// longest (Figure 8's 40 s), about 10 CPU-s on the report's grid.
inline constexpr double kMaxOptimumTrialTime = 400;

struct TaskOptimum {
  pendulum::OptimumResult result;
  double trial_time = 0;  // s, the trial's length (average reward = J / trial_time)
  double m = 0, l = 0;    // the condition's parameters
};

// Starts solving, in parallel, the optima of (run index, condition) pairs not
// yet known; returns at once. Nothing when data.optimum_nodes is 0.
void PrefetchPendulumOptima(const ReportData& data,
                            const std::vector<std::pair<int, int>>& run_conditions);

// The optimum of condition 0 ({m, l}) or 1 ({m2, l2}) of runs[run]'s
// environment, solving it if needed; nullopt for a run that is not a pendulum
// run, a configuration that does not resolve, trials longer than
// kMaxOptimumTrialTime, or data.optimum_nodes == 0.
std::optional<TaskOptimum> PendulumOptimumOf(const ReportData& data, int run, int condition);

// "optimum J 16.13, upright after 1.9 s, 18.1 of 20 s up" for a scorecard row;
// "" when there is none.
std::string OptimumContext(const ReportData& data, int run, int condition);

}  // namespace mmrl::dashboard
