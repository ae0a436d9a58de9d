// A confidence sequence for the mean of bounded observations from the
// empirical-Bernstein supermartingale of Howard, Ramdas, McAuliffe & Sekhon
// (2021), Ann. Statist. 49(2), with the predictable plug-in bets of
// Waudby-Smith & Ramdas (2024), JRSS-B 86(1), Theorem 2 ("PrPl-EB"). A
// closed form, O(1) per observation: the alternative to stats/betting_cs.h,
// which is tighter for bounded data but costs O(grid) per observation.
//
// With y_t = (x_t - lo) / (hi - lo) in [0, 1], bets l_t predictable (as in
// betting_cs.h, with log(2/alpha)), mu_{t-1} the regularised mean before y_t,
// v_t = (y_t - mu_{t-1})^2 and psi(l) = -log(1 - l) - l, for a candidate m
//
//   E+_t(m) = exp(sum l_i (y_i - m) - sum v_i psi(l_i))
//
// is a non-negative supermartingale when the conditional mean is m (and E-_t
// the same for 1 - y), so the interval
//
//   (sum l_i y_i -/+ (log(2/alpha) + sum v_i psi(l_i))) / sum l_i
//
// (each side at alpha/2) covers the mean at every t at once with probability
// >= 1 - alpha. The same validity conditions as betting_cs.h; its interval
// is the running intersection, and exact (no grid).
//
// Thread safety: a value; const methods from several threads, Add from one.
#pragma once

#include <cstdint>
#include <vector>

#include "stats/interval.h"

namespace mmrl::stats {

struct EmpiricalBernsteinCsOptions {
  double lo = 0;  // the observations' bounds, lo < hi
  double hi = 1;
  double alpha = 0.05;                  // 0 < alpha < 1
  double truncation = 0.5;              // bets l_t <= truncation < 1
  std::vector<double> thresholds = {};  // means c for PValueBelow / PValueAbove
};

class EmpiricalBernsteinCs {
 public:
  explicit EmpiricalBernsteinCs(EmpiricalBernsteinCsOptions options);

  void Add(double x);  // x in [lo, hi] (aborts otherwise)

  int64_t n() const { return t_; }
  // The running intersection, clipped to [lo, hi]; [lo, hi] at n = 0. Stays
  // at its last non-empty value if the intersection empties (empty()).
  Interval interval() const { return interval_; }
  bool empty() const { return empty_; }

  // Anytime-valid p-values: min(1, 2 / sup_k E+_k(c)) against H0: mean <= c,
  // and with E- against H0: mean >= c; c one of options().thresholds.
  double PValueBelow(double c) const;
  double PValueAbove(double c) const;

 private:
  struct Watch {
    double c, m;
    double sup_log_e_plus = 0, sup_log_e_minus = 0;
  };
  const Watch& Find(double c) const;

  EmpiricalBernsteinCsOptions options_;
  int64_t t_ = 0;
  double sum_y_ = 0;
  double sum_sq_dev_ = 0;  // for the bets' variance estimate
  double sum_l_ = 0, sum_ly_ = 0, sum_vpsi_ = 0;
  Interval interval_;
  bool empty_ = false;
  std::vector<Watch> watches_;
};

}  // namespace mmrl::stats
