// Seed-paired comparisons of two arms A and B. Agents run with the same seed
// face the same prey kinds and starts (common random numbers), so the unit of
// comparison is the per-seed pair (A_s, B_s), taken in seed order.
//
// - SignCs: the sign of A_s - B_s. With ties DROPPED (a tie says nothing
//   about which arm is better), the signs of the untied seeds are i.i.d.
//   Bernoulli(q), q = P(A better than B | no tie), and q gets Robbins's
//   beta-binomial confidence sequence (stats/bernoulli_cs.h); "A better than
//   B" is q > 1/2, the sign test's alternative. Values may be infinite: a run
//   that never reached a criterion is "beyond the run" and orders last
//   (two such runs tie). Needs only that seeds are i.i.d. across pairs; the
//   pair's members may depend on each other in any way.
// - PairedMeanCs: the mean of d_s = A_s - B_s by betting
//   (stats/betting_cs.h, Waudby-Smith & Ramdas 2024), for a statistic
//   bounded in [lo, hi], so d_s in [-(hi - lo), hi - lo]. Valid under the same
//   conditions as BettingCs for the d_s.
// Both orient the difference so that "better" is positive: with
// higher_is_better = false (e.g. trials to criterion) they use B_s - A_s.
//
// Thread safety: values; const methods from several threads, Add from one.
#pragma once

#include <cstdint>
#include <vector>

#include "stats/bernoulli_cs.h"
#include "stats/betting_cs.h"

namespace mmrl::stats {

class SignCs {
 public:
  // `thresholds`: values of q for p-values (1/2 for "A better than B").
  SignCs(double alpha, bool higher_is_better, std::vector<double> thresholds = {0.5},
         BetaPrior prior = {});

  // One seed's pair; a and b must not be NaN (aborts). a == b is a tie.
  void AddPair(double a, double b);

  int64_t pairs() const { return pairs_; }  // every pair added, ties included
  int64_t ties() const { return pairs_ - cs_.n(); }
  int64_t wins() const { return cs_.successes(); }  // pairs where A is better
  // The confidence sequence on q over the untied pairs.
  const BernoulliCs& cs() const { return cs_; }

 private:
  bool higher_is_better_;
  int64_t pairs_ = 0;
  BernoulliCs cs_;
};

class PairedMeanCs {
 public:
  // `options` describe the statistic itself: lo, hi are the bounds of A_s and
  // B_s; thresholds are values of the mean difference (0 for "better", -margin
  // for non-inferiority, +-margin for equivalence). The betting CS then runs on
  // [-(hi - lo), hi - lo] with the same grid.
  PairedMeanCs(const BettingCsOptions& options, bool higher_is_better);

  // One seed's pair, both in [lo, hi] (aborts otherwise).
  void AddPair(double a, double b);

  const BettingCs& cs() const { return cs_; }

 private:
  static BettingCsOptions DifferenceOptions(const BettingCsOptions& options);
  double lo_, hi_;
  bool higher_is_better_;
  BettingCs cs_;
};

}  // namespace mmrl::stats
