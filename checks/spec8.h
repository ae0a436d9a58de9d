// SPEC 8's acceptance checks on one run's data, shared by the experiment tests
// (tests/experiments/) and the report (dashboard/): the learning trial and
// retention of Figure 7, the split, regime coverage and torque-gain floor of
// Figure 8, and the value and prediction maps of Figure 3. Each takes plain
// per-trial or per-module values, so that a test reading TrialMetrics and the
// report reading the store apply the same rule. The Figure 5 band is in
// checks/mlqc_model.h.
//
// Pure functions, thread-safe.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace mmrl::checks {

// SPEC 8, Fig. 7: a trial succeeds with upright_time >= 10 s; the learning
// trial L is the first trial that starts 3 consecutive successes.
inline constexpr double kSuccessSeconds = 10;
inline constexpr int kSuccessStreak = 3;
inline constexpr int kLearnedWithin = 100;  // "learned": L <= 100

// L (1-based) over per-trial upright times (NaN: not stored, a failure);
// +inf if never.
double LearningTrial(std::span<const double> upright);

// The fraction of trials first..last (1-based) with upright_time >= 10 s,
// over the trials whose upright time is stored (not NaN) and, with
// `conditions` (per trial), whose condition is `condition`; NaN if none.
// Retention (SPEC 5.8, 8) is this over trials 91-100 of a learned run.
double SuccessFraction(std::span<const double> upright, int first, int last,
                       std::span<const int> conditions = {}, int condition = -1);

// SPEC 8, Fig. 8: the signs of the modules' a21 at the switch trial.
struct SignSplit {
  int negative = 0, positive = 0;
  bool both_sides() const { return negative > 0 && positive > 0; }
  bool two_two() const { return negative == 2 && positive == 2; }
};
SignSplit SplitOfA21(std::span<const double> a21);

// SPEC 8, Fig. 8 goal: the modules' a21 cover the four regimes, short |a21|
// in [4, 14] and long |a21| in [0.3, 2.5], one of each sign.
struct RegimeCoverage {
  bool has[4] = {false, false, false, false};  // short bottom, short top, long bottom, long top
  bool ok() const { return has[0] && has[1] && has[2] && has[3]; }
  std::string missing() const;  // "short top, long bottom"
};
RegimeCoverage CoverageOfA21(std::span<const double> a21);

// SPEC 8, Fig. 8 floor, "a learned b does not collapse to its floor". [A] A
// run passes when the largest b of its modules at the switch trial is >= 0.5
// (b floor 0.02, true b 1).
inline constexpr double kBNotCollapsed = 0.5;
bool BNotCollapsed(double largest_b);

// SPEC 8, Fig. 3 on one module of the hunting task whose prey kind is
// `kind` (core/hunting/hunting_env.h): the prediction map F_i(.|(2,1), stay)
// peaks at (2,1) + p_kind with probability >= 0.9, and the value map V_i is
// highest on the five one-step cells -p_kind + h (h in actions). Maps are
// 49 cells (hunting::kCells).
struct PredictionPeak {
  int cell = -1;             // argmax cell
  double mass = 0;           // the map's value there
  bool at_expected = false;  // cell == (2,1) + p_kind
  bool ok() const { return at_expected && mass >= 0.9; }
};
PredictionPeak CheckPredictionMap(int kind, std::span<const double> prediction);
struct ValueTop5 {
  int one_step = 0;            // how many of the 5 highest cells are one-step catches
  bool top1_one_step = false;  // the highest cell is one
  bool ok() const { return one_step == 5; }
};
ValueTop5 CheckValueMap(int kind, std::span<const double> value);

}  // namespace mmrl::checks
