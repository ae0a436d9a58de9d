// A confidence sequence for the mean of bounded observations by betting:
// Waudby-Smith & Ramdas (2024), "Estimating means of bounded random variables
// by betting", JRSS-B 86(1), Sec. 4: the hedged capital process with the
// predictable plug-in bets.
//
// Observations x_t in [lo, hi] are rescaled to y_t in [0, 1]. For a candidate
// mean m, two gamblers bet on y_t >= m and on y_t <= m:
//
//   K+_t(m) = prod_{i<=t} (1 + l+_i(m) (y_i - m)),  l+_i(m) = min(l_i, c / m)
//   K-_t(m) = prod_{i<=t} (1 - l-_i(m) (y_i - m)),  l-_i(m) = min(l_i, c / (1 - m))
//   K_t(m)  = max(theta K+_t(m), (1 - theta) K-_t(m)),  theta = 1/2
//
// with the predictable plug-in bet (computed from y_1..y_{t-1} only)
//
//   l_t = sqrt(2 log(2/alpha) / (s2_{t-1} t log(1 + t))),
//   mu_t = (1/2 + sum_{i<=t} y_i) / (t + 1),
//   s2_t = (1/4 + sum_{i<=t} (y_i - mu_i)^2) / (t + 1),  s2_0 = 1/4,
//
// and truncation c = 1/2 (the paper's and the confseq package's defaults; [A]
// for this project). Under a true mean m each of K+, K- is a non-negative
// martingale starting at 1 whenever E[y_t | past] = m, so by Ville's inequality
// P(exists t: K_t(m) >= 1/alpha) <= alpha, and {m : K_t(m) < 1/alpha} is a
// time-uniform confidence sequence. Valid for any observations in [lo, hi]
// with a common conditional mean (i.i.d. seeds are a special case): however
// often it is looked at, whenever the seeds stop.
//
// Computation: K+ is decreasing in m and K- increasing (every factor is), so
// the confidence set is an interval and its excluded parts are a prefix and a
// suffix of [0, 1]. The capital is tracked on a grid of `grid` + 1 equally
// spaced candidate means; a point once excluded stays excluded (running
// intersection), so only the surviving points are updated. The interval is
// rounded outward to the grid: its ends are the last excluded grid points, so
// it contains the exact running intersection and is at most one grid step,
// (hi - lo) / grid, wider on each side. The p-values are exact (the capital at
// each threshold is tracked separately, not on the grid).
//
// Thread safety: a value; const methods from several threads, Add from one.
#pragma once

#include <cstdint>
#include <vector>

#include "stats/interval.h"

namespace mmrl::stats {

struct BettingCsOptions {
  double lo = 0;  // the observations' bounds, lo < hi (in the statistic's units)
  double hi = 1;
  double alpha = 0.05;  // 0 < alpha < 1
  // Grid resolution: grid + 1 candidate means, interval ends within
  // (hi - lo) / grid of the exact ones (outward). Cost: O(surviving points)
  // per observation.
  int grid = 1000;
  double truncation = 0.5;  // c above, 0 < c < 1
  // Means c whose p-values PValueBelow(c) / PValueAbove(c) are wanted (a
  // claim's threshold), in the statistic's units.
  std::vector<double> thresholds = {};
};

class BettingCs {
 public:
  explicit BettingCs(BettingCsOptions options);

  // x must lie in [lo, hi] (checked: aborts with the value otherwise; callers
  // validate user data first).
  void Add(double x);

  int64_t n() const { return t_; }
  double mean() const;  // the sample mean; NaN before the first observation
  const BettingCsOptions& options() const { return options_; }
  // The running intersection in the statistic's units, [lo, hi] at n = 0. If
  // every grid point is excluded (the data contradict a common mean;
  // probability <= alpha under the model) it stays at its last non-empty
  // value and empty() is true.
  Interval interval() const;
  bool empty() const { return empty_; }

  // Anytime-valid p-value against H0: mean <= c (evidence that the mean is
  // above c): min(1, 1 / sup_{k<=n} theta K+_k(c)); <= alpha exactly when
  // the exact running intersection lies above c. c must be one of
  // options().thresholds. 0 for c < lo (the null is empty), 1 for c >= hi.
  double PValueBelow(double c) const;
  // Against H0: mean >= c: min(1, 1 / sup_k (1 - theta) K-_k(c)).
  double PValueAbove(double c) const;

 private:
  struct Watch {
    double c;  // in the statistic's units
    double m;  // rescaled to [0, 1]
    double log_k_plus = 0, log_k_minus = 0;
    double sup_log_k_plus = 0, sup_log_k_minus = 0;
  };
  const Watch& Find(double c) const;
  double Bet() const;  // l_t for the next observation

  BettingCsOptions options_;
  double log_threshold_;  // log(1 / (alpha theta)) = log(2 / alpha)
  int64_t t_ = 0;
  double sum_y_ = 0;
  double sum_sq_dev_ = 0;  // sum (y_i - mu_i)^2
  // Grid state: candidate m_j = j / grid, capital K+ and K- (not logs: a
  // surviving point has both below 2 / alpha), truncations c / m_j and
  // c / (1 - m_j).
  std::vector<double> k_plus_, k_minus_, cap_plus_, cap_minus_;
  int first_ = 0, last_ = 0;  // the surviving grid points, first_ <= last_
  bool empty_ = false;
  std::vector<Watch> watches_;
};

}  // namespace mmrl::stats
