// Small-sample statistics for the report: intervals that stay honest for the
// 5-10 seeds a sweep usually has (never a normal z for a mean of few runs),
// and rank tests for "MMRL beats the baseline" (unpaired and paired by seed).
//
// Pure functions, thread-safe. NaN marks an interval that does not exist
// (fewer than 2 values for a mean, too few for a median interval).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace mmrl::dashboard {

// Distribution functions.
double NormalCdf(double x);
double NormalQuantile(double p);  // 0 < p < 1
// Student-t with `df` > 0 degrees of freedom.
double StudentTCdf(double t, double df);
double StudentTQuantile(double p, double df);  // 0 < p < 1
// Regularised incomplete beta I_x(a, b), 0 <= x <= 1, a, b > 0.
double RegularizedBeta(double x, double a, double b);

struct MeanInterval {
  int n = 0;
  double mean = 0;  // NaN when n == 0
  double sd = 0;    // sample sd (n - 1); NaN when n < 2
  double lo = 0;    // NaN when n < 2
  double hi = 0;
};

// mean +- t_{(1+level)/2, n-1} * sd / sqrt(n).
MeanInterval StudentTInterval(std::span<const double> x, double level = 0.95);

struct Interval {
  double lo = 0;
  double hi = 0;
};

// Percentile bootstrap interval of the mean: `resamples` resamples of size n
// drawn with replacement by Rng(seed) (core/util/rng.h), so a fixed seed gives
// the same interval on every machine; the interval is the (1-level)/2 and
// (1+level)/2 quantiles (linear interpolation) of the resampled means.
// NaN for n == 0.
Interval BootstrapMeanInterval(std::span<const double> x, double level = 0.95,
                               int resamples = 10000, uint64_t seed = 20020601);

// Wilson score interval of a binomial proportion k/n (0 <= k <= n, n >= 1).
Interval WilsonInterval(int k, int n, double level = 0.95);

// Median with its distribution-free interval [x_(j), x_(n+1-j)] (order
// statistics, binomial(n, 1/2)), the largest j whose coverage
// 1 - 2 P(B <= j-1) is still >= level. Infinite values are allowed (a run that
// never reached a criterion) and sort last. lo/hi are NaN when n is too small
// for any such interval (n < 6 at 95%).
struct MedianInterval {
  int n = 0;
  double median = 0;  // NaN when n == 0
  double lo = 0;
  double hi = 0;
  double coverage = 0;  // the interval's exact coverage
};
MedianInterval MedianWithInterval(std::vector<double> x, double level = 0.95);

// Mann-Whitney U test of x against y (two-sided).
//   u      = #{(i,j): x_i > y_j} + 0.5 #{x_i == y_j}   (scipy's U1)
//   p      = exact (the null distribution of U by the Gaussian-binomial
//            recurrence) when there are no ties and n1 + n2 <= 60; otherwise
//            the normal approximation with tie correction and a 0.5
//            continuity correction.
//   a      = u / (n1 n2): the probability that an x exceeds a y (ties count
//            1/2), the common-language effect size; r = 2a - 1 is the
//            rank-biserial correlation.
struct MannWhitney {
  int n1 = 0, n2 = 0;
  double u = 0;
  double p = 1;
  double a = 0.5;
  double r = 0;
  bool exact = false;
};
MannWhitney MannWhitneyU(std::span<const double> x, std::span<const double> y);

// Wilcoxon signed-rank test of paired samples (Wilcoxon 1945, "Individual
// comparisons by ranking methods"), two-sided: x[i] and y[i] are one pair
// (here: two agents run with the same seed, which face the same prey kinds,
// starts and noise streams).
//   d_i = x_i - y_i; zero differences are dropped (Wilcoxon's own rule), the
//   rest ranked by |d_i| with mid-ranks for ties.
//   w_plus = sum of the ranks of d_i > 0 (scipy's statistic is min(w+, w-)).
//   p      = exact (the null distribution of W+ over the nonzero pairs, by
//            counting subsets of ranks) when no |d_i| tie and at most 60
//            pairs are nonzero; otherwise the
//            normal approximation with tie correction and a 0.5 continuity
//            correction.
//   a      = (#{d_i > 0} + 0.5 #{d_i == 0}) / n: the share of pairs in which
//            x is the larger (ties 1/2), over all n pairs.
//   r      = (w+ - w-) / (w+ + w-): the matched-pairs rank-biserial correlation.
// x and y must have the same length. NaN statistics for n == 0; p = 1 when
// every difference is zero.
struct SignedRank {
  int n = 0;        // pairs
  int nonzero = 0;  // pairs with d_i != 0
  double w_plus = 0;
  double p = 1;
  double a = 0.5;
  double r = 0;
  bool exact = false;
};
SignedRank WilcoxonSignedRank(std::span<const double> x, std::span<const double> y);

// ---- Across seeds as Agarwal et al. (2021, NeurIPS, "Deep reinforcement
// learning at the edge of the statistical precipice") report it ----

// The interquartile mean: the mean of the empirical distribution between its
// 25% and 75% quantiles, the sorted values weighted by their overlap with the
// middle half (so with n = 10 the middle 6, the outer two of them at weight
// 1/2). Equals rliable's scipy trim_mean(x, 0.25) when n is a multiple of 4.
// NaN for an empty sample.
double InterquartileMean(std::vector<double> x);

// Percentile bootstrap interval of InterquartileMean, as BootstrapMeanInterval.
Interval BootstrapIqmInterval(std::span<const double> x, double level = 0.95, int resamples = 2000,
                              uint64_t seed = 20020601);

// Probability of improvement P(X > Y) = U / (n m), ties 1/2 (Agarwal et al.
// 2021), with a percentile bootstrap interval that resamples x and y
// independently (rliable's stratified bootstrap). NaN for an empty sample.
struct Improvement {
  double p = 0.5;
  Interval ci;
};
Improvement ProbabilityOfImprovement(std::span<const double> x, std::span<const double> y,
                                     double level = 0.95, int resamples = 2000,
                                     uint64_t seed = 20020601);

// The smallest standardised effect (Cohen's d) a two-sided two-sample t test
// at `alpha` detects with `power` with n1 and n2 seeds per arm:
// (t_{1-alpha/2, df} + t_{power, df}) sqrt(1/n1 + 1/n2), df = n1 + n2 - 2
// (the usual approximation of the noncentral t; Colas, Sigaud, Oudeyer 2018,
// "How many random seeds?"). NaN when df < 1.
double SmallestDetectableEffect(int n1, int n2, double alpha = 0.05, double power = 0.8);

// The half-width of the Dvoretzky-Kiefer-Wolfowitz band of an empirical
// distribution function of n values at `level` (Massart 1990's constant):
// sqrt(ln(2 / (1 - level)) / (2 n)); the band holds for every threshold at once.
double DkwHalfWidth(int n, double level = 0.95);

}  // namespace mmrl::dashboard
