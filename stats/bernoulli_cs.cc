#include "stats/bernoulli_cs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "stats/root.h"

namespace mmrl::stats {
namespace {

// lgamma_r (glibc, declared through <cmath>): std::lgamma writes the global
// signgam, a data race when claims are evaluated on several threads.
double LogGamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}

double LogBeta(double a, double b) { return LogGamma(a) + LogGamma(b) - LogGamma(a + b); }

// x log y with 0 log 0 = 0.
double XLogY(double x, double y) { return x == 0 ? 0 : x * std::log(y); }

// log of the mixture's marginal likelihood over the Beta prior (the numerator
// of M_n(p) over B(a, b)).
double LogMarginal(double s, double f, BetaPrior prior) {
  return LogBeta(prior.a + s, prior.b + f) - LogBeta(prior.a, prior.b);
}
// The same with log B(a, b) computed once (BernoulliCs::log_beta_prior_).
double LogMarginal(double s, double f, BetaPrior prior, double log_beta_prior) {
  return LogBeta(prior.a + s, prior.b + f) - log_beta_prior;
}

double LogLikelihood(double s, double f, double p) { return XLogY(s, p) + XLogY(f, 1 - p); }

void CheckAlpha(double alpha) {
  if (!(alpha > 0 && alpha < 1)) {
    std::fprintf(stderr, "stats: alpha = %g is outside (0, 1)\n", alpha);
    std::abort();
  }
}

// The lower end of {p : log M(p) < log(1/alpha)} for s successes and f
// failures, searched above `from` (a point known to be excluded, or 0).
// g(p) = log M(p) - log(1/alpha) is convex in p and decreasing on [0, s/n].
// Returns NaN when no point of [from, 1] is inside (only possible for from > 0).
double LowerEnd(double s, double f, double log_marginal, double log_threshold, double from) {
  const double p_hat = s / (s + f);
  auto g = [&](double p) { return log_marginal - LogLikelihood(s, f, p) - log_threshold; };
  auto dg = [&](double p) { return -s / p + f / (1 - p); };
  if (g(from) < 0) return from;
  if (p_hat <= from) return std::nan("");
  return SolveFromExcluded(g, dg, from, p_hat);
}

}  // namespace

double LogBetaBinomialMixture(int64_t successes, int64_t n, double p, BetaPrior prior) {
  const auto s = static_cast<double>(successes);
  const auto f = static_cast<double>(n - successes);
  return LogMarginal(s, f, prior) - LogLikelihood(s, f, p);
}

Interval BetaBinomialInterval(int64_t successes, int64_t n, double alpha, BetaPrior prior) {
  CheckAlpha(alpha);
  if (n == 0) return {0, 1};
  const auto s = static_cast<double>(successes);
  const auto f = static_cast<double>(n - successes);
  const double log_threshold = std::log(1 / alpha);
  // The upper end is the lower end of the mirrored problem (q = 1 - p).
  const double lo = LowerEnd(s, f, LogMarginal(s, f, prior), log_threshold, 0);
  const double hi = 1 - LowerEnd(f, s, LogMarginal(s, f, prior), log_threshold, 0);
  return {lo, hi};
}

BernoulliCs::BernoulliCs(double alpha, std::vector<double> thresholds, BetaPrior prior)
    : alpha_(alpha), prior_(prior), log_beta_prior_(LogBeta(prior.a, prior.b)) {
  CheckAlpha(alpha);
  for (double c : thresholds) watches_.push_back({c});
}

void BernoulliCs::Add(bool success) {
  ++n_;
  if (success) ++successes_;
  const auto s = static_cast<double>(successes_);
  const auto f = static_cast<double>(n_ - successes_);
  const double log_marginal = LogMarginal(s, f, prior_, log_beta_prior_);
  const double p_hat = s / (s + f);
  for (Watch& w : watches_) {
    if (w.c >= 0 && w.c <= 1) {
      // inf over the null of M: the likelihood's maximum over the null.
      const double below = log_marginal - LogLikelihood(s, f, std::min(p_hat, w.c));
      const double above = log_marginal - LogLikelihood(s, f, std::max(p_hat, w.c));
      w.sup_log_e_below = std::max(w.sup_log_e_below, below);
      w.sup_log_e_above = std::max(w.sup_log_e_above, above);
    }
  }
  if (empty_) return;
  const double log_threshold = std::log(1 / alpha_);
  const double lo = LowerEnd(s, f, log_marginal, log_threshold, interval_.lo);
  // B(b + f, a + s) = B(a + s, b + f): the mirrored problem has the same marginal.
  const double hi = 1 - LowerEnd(f, s, log_marginal, log_threshold, 1 - interval_.hi);
  if (std::isnan(lo) || std::isnan(hi) || lo > hi) {
    empty_ = true;
    return;
  }
  interval_ = {lo, hi};
}

const BernoulliCs::Watch& BernoulliCs::Find(double c) const {
  for (const Watch& w : watches_) {
    if (w.c == c) return w;
  }
  std::fprintf(stderr, "stats: BernoulliCs p-value asked at %g, which is no threshold given\n", c);
  std::abort();
}

double BernoulliCs::PValueBelow(double c) const {
  const Watch& w = Find(c);
  if (c < 0) return 0;  // no rate is below 0: the null is empty
  if (c >= 1) return 1;
  return std::min(1.0, std::exp(-w.sup_log_e_below));
}

double BernoulliCs::PValueAbove(double c) const {
  const Watch& w = Find(c);
  if (c > 1) return 0;
  if (c <= 0) return 1;
  return std::min(1.0, std::exp(-w.sup_log_e_above));
}

}  // namespace mmrl::stats
