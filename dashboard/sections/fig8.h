// Figure 8 of the report (sections/fig8.cc): the non-stationary pendulum,
// a21 of every module, the average reward per trial, the learned section
// lines, and their scorecard rows (SPEC 8, Fig. 8: the split at the switch,
// the b floor, and the trial-200 goals; checks/spec8.h).
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "checks/spec8.h"
#include "dashboard/report_data.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

// Figure 8: the non-stationary MLQC group (switch_trial > 0; the sweep
// "figure8" first, then most seeds), -1 if none.
int PickFigure8Group(const ReportData& data);
// The (run, condition) pairs whose optima Figure 8 shows: both conditions of
// one run of that group; reads only runs and groups.
std::vector<std::pair<int, int>> Figure8OptimumRuns(const ReportData& data);
struct Figure8Split {
  int switch_trial = 0;
  int n = 0;  // runs with a21 of every module at the switch trial
  int both_sides = 0, two_two = 0;
  std::string splits;  // "1+3 x2, 2+2 x5, ..." (modules with a21 < 0 + a21 > 0)
  // Per run, the mean over trials reward_first..reward_last on condition 0 of
  // the average reward reward / (steps dt); then over runs.
  int reward_first = 0, reward_last = 0;
  MeanInterval reward;
  // Floor (SPEC 8): "a learned b does not collapse to its floor". [A] As in
  // tests/experiments/pendulum_figures_test.cc: a run passes when the largest
  // b of its modules at the switch trial is >= kBNotCollapsed.
  bool learn_b = false;
  int b_n = 0, b_ok = 0;                                        // runs with b of every module
  double b_floor = 0;                                           // of the first run
  double b_max_min = std::numeric_limits<double>::quiet_NaN();  // min over runs of max_i b_i
  // Goals at the last trial (SPEC 8: "at trial 200"), over the last 20 trials
  // (181-200) against the first 20 after the switch (51-70).
  int last_trial = 0, late_first = 0, early_last = 0;
  // Coverage: a21 of the modules covers the 4 regimes, short |a21| in
  // [4, 14], long |a21| in [0.3, 2.5], one of each sign.
  int cover_n = 0, covered = 0;
  std::string cover_detail;  // per run: the a21 at the last trial, "ok" or what is missing
  // Per run, means over the window of the short ({m, l}, condition 0) and long
  // (condition 1) trials: average reward (1/trial time) of r dt, and the
  // fraction with upright_time >= 10 s.
  MeanInterval short_reward_late, short_success_late;
  MeanInterval long_success_late, long_reward_early, long_reward_late, long_reward_change;
};
using checks::kBNotCollapsed;
Figure8Split MeasureFigure8(const ReportData& data, int group);

}  // namespace mmrl::dashboard
