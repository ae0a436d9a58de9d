// The pendulum half of the report's analysis (Figures 5-8; SPEC 8): which
// groups each figure shows, the learning trial L and retention, the learned
// models of Figures 5 and 6 checked against SPEC 8's bands, and Figure 8's
// split, floor and goals; their scorecard rows (AppendPendulumClaims).
//
// Pure functions of ReportData, thread-safe.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "checks/mlqc_model.h"
#include "checks/spec8.h"
#include "dashboard/analysis.h"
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

// Figure 8: the non-stationary MLQC group (switch_trial > 0; the sweep
// "figure8" first, then most seeds), -1 if none.
int PickFigure8Group(const ReportData& data);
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

// One module's model from a 'model' snapshot (the layout and SPEC 8's
// Figure 5 band live in checks/mlqc_model.h), with R_i from the run's
// resolved configuration.
using checks::IsBottomModule;
using checks::IsTopModule;
using checks::ModuleModel;
std::optional<ModuleModel> ParseModuleModel(const SnapshotArray& a, const RunInfo& run);

// Figures 5 and 6: the stationary MLQC groups with 2 and 8 modules (the sweep
// "figure4-6" first, then the most snapshot trials of the first run, then
// most seeds), -1 where none has 'model' snapshots; groups from exact initial
// models are left out. exact: the stationary MLQC(2) group with exact_init
// (SPEC 8, Fig. 5: "with exact initial models plus learning"; the sweep
// "figure5-exact" first, then the same preferences).
struct Figure56Groups {
  int fig5 = -1, fig6 = -1;
  int exact = -1;
};
Figure56Groups PickFigure56Groups(const ReportData& data);

// The Figure 5 check on every seed of a group, at its latest 'model'
// snapshot: a seed holds when it has a bottom and a top module.
struct Figure56Seed {
  int run = -1;
  int64_t seed = 0;
  double L = 0;  // learning trial (inf: never)
  bool learned = false;
  int snapshot_trial = 0;
  int modules = 0, bottom = 0, top = 0;  // modules parsed, of them bottom / top
  bool ok = false;
  std::string why;  // what fails, e.g. "top: a21 +3.1 < 4"
};
struct Figure56Check {
  int group = -1;
  std::vector<Figure56Seed> seeds;  // seed order; seeds with a snapshot only
  int learned = 0, learned_ok = 0;  // learned seeds, of them holding
  int all_ok = 0;                   // holding among all seeds
  // Ranges over the bottom / top modules of the learned seeds that hold:
  // a21, max Re eig(A - BK), and the top's |wrap(peak - pi)|.
  struct Range {
    double lo = std::numeric_limits<double>::infinity();
    double hi = -std::numeric_limits<double>::infinity();
    void Add(double v) {
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
    }
  };
  Range bottom_a21, bottom_cl, top_a21, top_cl, top_peak_off;
};
Figure56Check CheckFigure56(const ReportData& data, int group);

// Appends the pendulum rows (Figures 4-8) to the scorecard.
void AppendPendulumClaims(const ReportData& data, const std::vector<GroupStats>& stats,
                          std::vector<ClaimResult>* out);

}  // namespace mmrl::dashboard
