// A confidence sequence for a Bernoulli rate p: Robbins's beta-binomial
// mixture (Robbins 1970, "Statistical methods related to the law of the
// iterated logarithm", Ann. Math. Statist. 41(5); in the form of Howard,
// Ramdas, McAuliffe & Sekhon 2021, Ann. Statist. 49(2), whose conjugate
// "beta-binomial" mixture boundary this is).
//
// With s successes in n i.i.d. Bernoulli(p) trials and a Beta(a, b) mixing
// prior over the alternative p', the mixture likelihood ratio
//
//   M_n(p) = B(a + s, b + n - s) / (B(a, b) p^s (1 - p)^(n - s))
//
// is a non-negative martingale with M_0 = 1 under p, so by Ville's inequality
// P(exists n: M_n(p) >= 1/alpha) <= alpha. The set {p : M_n(p) < 1/alpha} is
// an interval (log M_n is convex in p) and holds p at every n at once with
// probability >= 1 - alpha: valid however often it is looked at and whenever
// the seeds stop, as long as the trials are independent with one common p.
// The endpoints have no closed form; they are found by a safeguarded Newton
// iteration to 1e-12 and rounded outward (the interval reported contains the
// exact one).
//
// Default prior: Jeffreys, Beta(1/2, 1/2). It is symmetric (no preferred
// rate), invariant, and puts more mass near 0 and 1 than the uniform prior, so
// the rates this project claims most (0.9-1.0 success rates) are decided
// sooner than with Beta(1, 1) (rate 0.95 against p0 = 0.7: 90% of sweeps
// decided by 36 seeds, against 43); for rates near 1/2 the uniform prior is
// slightly quicker (0.5 against 0.3: median 39 seeds, against 45). The
// example tests/stats/seeds_to_decision.cc prints both. The prior only
// shapes the width: coverage holds for any prior.
//
// Thread safety: a BernoulliCs is a value; const methods may be called from
// several threads, Add from one.
#pragma once

#include <cstdint>
#include <vector>

#include "stats/interval.h"

namespace mmrl::stats {

// Beta(a, b) mixing prior of the mixture; a, b > 0.
struct BetaPrior {
  double a = 0.5;  // Jeffreys
  double b = 0.5;
};

// log M_n(p) above, for 0 <= successes <= n and 0 <= p <= 1 (+inf where the
// likelihood of p is 0, e.g. p = 0 with a success).
double LogBetaBinomialMixture(int64_t successes, int64_t n, double p, BetaPrior prior = {});

// {p : M_n(p) < 1/alpha} at one (successes, n), not intersected over earlier
// n (use BernoulliCs for a stream). [0, 1] for n = 0. 0 < alpha < 1.
Interval BetaBinomialInterval(int64_t successes, int64_t n, double alpha, BetaPrior prior = {});

// The running intersection of BetaBinomialInterval over a stream of trials,
// and anytime-valid p-values for one-sided nulls at given thresholds.
class BernoulliCs {
 public:
  // `thresholds`: the rates c whose p-values PValueBelow(c) / PValueAbove(c)
  // are wanted (a claim's p0); each is tracked exactly at every n.
  explicit BernoulliCs(double alpha, std::vector<double> thresholds = {}, BetaPrior prior = {});

  void Add(bool success);

  int64_t n() const { return n_; }
  int64_t successes() const { return successes_; }
  double alpha() const { return alpha_; }
  // The running intersection, [0, 1] before the first trial. If the
  // intersection ever becomes empty (the data contradict a constant rate;
  // probability <= alpha under the model) it stays at its last non-empty
  // value and empty() is true.
  Interval interval() const { return interval_; }
  bool empty() const { return empty_; }

  // Anytime-valid p-value against H0: p <= c (evidence that p > c):
  // 1 / sup_{k <= n} inf_{p <= c} M_k(p), capped at 1. For every stopping
  // rule, P(PValueBelow(c) <= x) <= x under H0; PValueBelow(c) <= alpha
  // exactly when the running interval lies above c. `c` must be one of the
  // thresholds given to the constructor.
  double PValueBelow(double c) const;
  // Against H0: p >= c (evidence that p < c).
  double PValueAbove(double c) const;

 private:
  struct Watch {
    double c;
    double sup_log_e_below = 0;  // log sup_k inf_{p <= c} M_k(p), k = 0 included
    double sup_log_e_above = 0;
  };
  const Watch& Find(double c) const;

  double alpha_;
  BetaPrior prior_;
  double log_beta_prior_;  // log B(a, b)
  int64_t n_ = 0;
  int64_t successes_ = 0;
  Interval interval_{0, 1};
  bool empty_ = false;
  std::vector<Watch> watches_;
};

}  // namespace mmrl::stats
