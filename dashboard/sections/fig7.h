// Figure 7 of the report (sections/fig7.cc): J per trial of MLQC(2, 4, 8)
// and the actor-critic, the learning trial L and retention of each seed, and
// their scorecard rows (SPEC 8, Fig. 7: floor and goal tiers, B1 and b2).
#pragma once

#include <limits>
#include <utility>
#include <vector>

#include "dashboard/report_data.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

// Figure 7's groups: stationary pendulum groups of MLQC with 2, 4 and 8
// modules and of the actor-critic. Preference: the sweep "figure7", then the
// preset b1 (the default, SPEC 5.8), then most seeds, then the trial count
// closest to 100 (at least 100). MLQC groups from exact initial models
// (exact_init) are never picked: Figure 7 learns from random models. ac_long:
// the actor-critic group with the most trials (its L over the longest study).
// b2: the same picks among MLQC groups of the preset b2 (the revised reading
// of core/pendulum/mlqc.h), the sweep "figure7-b2" first; -1 where none.
inline constexpr int kFigure7Modules[3] = {2, 4, 8};
struct Figure7Groups {
  int mlqc[3] = {-1, -1, -1};
  int ac = -1, ac_long = -1;
  int b2[3] = {-1, -1, -1};
};
Figure7Groups PickFigure7Groups(const ReportData& data);
// The (run, condition) pairs whose optima (dashboard/pendulum_optimum.h)
// Figure 7 shows: one run of each of those groups; reads only runs and groups.
std::vector<std::pair<int, int>> Figure7OptimumRuns(const ReportData& data);

// The learning trial L (SPEC 8: the first trial that starts 3 consecutive
// trials with upright_time >= 10 s, inf if none) of each seed of a group.
struct LearningSummary {
  std::vector<double> per_seed;                                      // seed order
  int n = 0, learned = 0;                                            // learned: L <= within
  Interval learned_ci;                                               // Wilson 95%
  double median_learned = std::numeric_limits<double>::quiet_NaN();  // median L, learned seeds
  double median_all = std::numeric_limits<double>::quiet_NaN();      // never = inf
  // Retention (SPEC 5.8, 8): per learned seed, the fraction of its last 10
  // trials (91-100 of a 100-trial run) with upright_time >= 10 s; their mean
  // with a Student-t interval over the learned seeds.
  int retention_first = 0, retention_last = 0;
  std::vector<double> retention_per_seed;  // learned seeds, seed order
  MeanInterval retention;
};
LearningSummary SummariseLearning(const ReportData& data, int group, double within);
// SPEC 8's goal tier for MLQC(2): >= 8/10 learned, median L <= 40, retention >= 0.8.
bool Mlqc2GoalHolds(const LearningSummary& ls);

}  // namespace mmrl::dashboard
