// The report's statistics against values computed by hand (shown in the
// comments) or taken from standard tables.
#include "dashboard/stats.h"

#include "dashboard/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace mmrl::dashboard {
namespace {

constexpr double kTableTol = 1e-6;  // tables give 7 significant digits
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(StudentTTest, QuantilesMatchTables) {
  // Two-sided 95% critical values t_{0.975, df}.
  EXPECT_NEAR(StudentTQuantile(0.975, 1), 12.7062047, 1e-5);
  EXPECT_NEAR(StudentTQuantile(0.975, 2), 4.3026527, kTableTol);
  EXPECT_NEAR(StudentTQuantile(0.975, 4), 2.7764451, kTableTol);
  EXPECT_NEAR(StudentTQuantile(0.975, 9), 2.2621572, kTableTol);
  EXPECT_NEAR(StudentTQuantile(0.975, 30), 2.0422725, kTableTol);
  EXPECT_NEAR(StudentTQuantile(0.995, 9), 3.2498355, kTableTol);
  EXPECT_NEAR(StudentTQuantile(0.025, 9), -2.2621572, kTableTol);
  EXPECT_EQ(StudentTQuantile(0.5, 5), 0.0);
  // Large df tends to the normal quantile, 1.959964.
  EXPECT_NEAR(StudentTQuantile(0.975, 1e6), 1.959966, 1e-5);
  EXPECT_NEAR(NormalQuantile(0.975), 1.9599640, kTableTol);
  EXPECT_TRUE(std::isnan(StudentTQuantile(1.0, 3)));
}

TEST(StudentTTest, CdfInvertsQuantileAndIsSymmetric) {
  for (double df : {1.0, 3.0, 9.0, 50.0}) {
    for (double p : {0.6, 0.9, 0.975, 0.999}) {
      EXPECT_NEAR(StudentTCdf(StudentTQuantile(p, df), df), p, 1e-10) << df << " " << p;
    }
    EXPECT_NEAR(StudentTCdf(-1.3, df) + StudentTCdf(1.3, df), 1.0, 1e-12);
  }
  // df = 1 is the Cauchy distribution: F(1) = 3/4.
  EXPECT_NEAR(StudentTCdf(1.0, 1), 0.75, 1e-12);
}

TEST(StudentTTest, IntervalByHand) {
  // x = 1..5: mean 3, sd = sqrt(2.5), se = sqrt(0.5), t_{0.975,4} = 2.7764451
  // half-width = 2.7764451 * 0.70710678 = 1.9632432.
  const std::vector<double> x = {1, 2, 3, 4, 5};
  const MeanInterval m = StudentTInterval(x);
  EXPECT_EQ(m.n, 5);
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  EXPECT_NEAR(m.sd, std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(m.lo, 3 - 1.9632432, 1e-6);
  EXPECT_NEAR(m.hi, 3 + 1.9632432, 1e-6);
  // The t interval is wider than a normal-z interval would be (1.96 * se = 1.386).
  EXPECT_GT(m.hi - m.mean, 1.9);
}

TEST(StudentTTest, DegenerateSamples) {
  const MeanInterval none = StudentTInterval(std::vector<double>{});
  EXPECT_EQ(none.n, 0);
  EXPECT_TRUE(std::isnan(none.mean));
  const MeanInterval one = StudentTInterval(std::vector<double>{4.2});
  EXPECT_DOUBLE_EQ(one.mean, 4.2);
  EXPECT_TRUE(std::isnan(one.lo));
  EXPECT_TRUE(std::isnan(one.hi));
  const MeanInterval flat = StudentTInterval(std::vector<double>{2, 2, 2});
  EXPECT_DOUBLE_EQ(flat.lo, 2.0);
  EXPECT_DOUBLE_EQ(flat.hi, 2.0);
}

TEST(WilsonTest, MatchesHandComputedIntervals) {
  // centre = (p + z^2/2n) / (1 + z^2/n), half = z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n)
  // with z = 1.959964 (values checked with a calculator).
  Interval w = WilsonInterval(8, 10);
  EXPECT_NEAR(w.lo, 0.4901625, 1e-6);
  EXPECT_NEAR(w.hi, 0.9433178, 1e-6);
  w = WilsonInterval(0, 10);
  EXPECT_DOUBLE_EQ(w.lo, 0.0);
  EXPECT_NEAR(w.hi, 0.2775328, 1e-6);
  w = WilsonInterval(10, 10);
  EXPECT_NEAR(w.lo, 0.7224672, 1e-6);
  EXPECT_DOUBLE_EQ(w.hi, 1.0);
  w = WilsonInterval(3, 7);
  EXPECT_NEAR(w.lo, 0.1582199, 1e-6);
  EXPECT_NEAR(w.hi, 0.7495416, 1e-6);
  w = WilsonInterval(50, 100);
  EXPECT_NEAR(w.lo, 0.4038315, 1e-6);
  EXPECT_NEAR(w.hi, 0.5961685, 1e-6);
  EXPECT_TRUE(std::isnan(WilsonInterval(3, 0).lo));
  EXPECT_TRUE(std::isnan(WilsonInterval(4, 3).lo));
}

TEST(BootstrapTest, TwoPointSampleGivesBinomialQuantiles) {
  // Five 0s and five 1s: a resampled mean is Binomial(10, 1/2) / 10. P(B <= 1) =
  // 11/1024 = 1.07% < 2.5% < P(B <= 2) = 5.47%, so with 10 000 resamples the
  // 2.5% quantile is 0.2 and (by symmetry) the 97.5% quantile is 0.8.
  const std::vector<double> x = {0, 0, 0, 0, 0, 1, 1, 1, 1, 1};
  const Interval b = BootstrapMeanInterval(x, 0.95, 10000, 7);
  EXPECT_DOUBLE_EQ(b.lo, 0.2);
  EXPECT_DOUBLE_EQ(b.hi, 0.8);
}

TEST(BootstrapTest, FixedSeedIsReproducibleAndCloseToTheory) {
  std::vector<double> x;
  for (int i = 1; i <= 10; ++i) x.push_back(i);
  const Interval a = BootstrapMeanInterval(x, 0.95, 10000, 20020601);
  const Interval b = BootstrapMeanInterval(x, 0.95, 10000, 20020601);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  // The resampled mean has sd sqrt(8.25 / 10) = 0.9083 around 5.5; its 2.5% and
  // 97.5% quantiles are near 5.5 -+ 1.96 * 0.9083 = [3.72, 7.28].
  EXPECT_NEAR(a.lo, 3.72, 0.15);
  EXPECT_NEAR(a.hi, 7.28, 0.15);
  // Golden values for this seed (our own PRNG, bit-identical everywhere).
  EXPECT_DOUBLE_EQ(a.lo, 3.7);
  EXPECT_DOUBLE_EQ(a.hi, 7.3);
  // A constant sample has a zero-width interval; an empty one none.
  const Interval c = BootstrapMeanInterval(std::vector<double>{3, 3, 3});
  EXPECT_DOUBLE_EQ(c.lo, 3.0);
  EXPECT_DOUBLE_EQ(c.hi, 3.0);
  EXPECT_TRUE(std::isnan(BootstrapMeanInterval(std::vector<double>{}).lo));
}

TEST(MedianTest, OrderStatisticInterval) {
  // n = 10: P(B <= 1) = 11/1024, P(B <= 2) = 56/1024 > 2.5%, so j = 2 and the
  // interval is [x_(2), x_(9)] with coverage 1 - 22/1024 = 0.978515625.
  std::vector<double> x = {7, 3, 10, 1, 5, 9, 2, 8, 4, 6};
  const MedianInterval m = MedianWithInterval(x);
  EXPECT_DOUBLE_EQ(m.median, 5.5);
  EXPECT_DOUBLE_EQ(m.lo, 2.0);
  EXPECT_DOUBLE_EQ(m.hi, 9.0);
  EXPECT_DOUBLE_EQ(m.coverage, 0.978515625);
  // n = 5: even [x_(1), x_(5)] covers only 1 - 2/32 = 93.75% < 95%.
  const MedianInterval small = MedianWithInterval({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(small.median, 3.0);
  EXPECT_TRUE(std::isnan(small.lo));
  // Runs that never reached the criterion count as +inf and sort last.
  const MedianInterval never =
      MedianWithInterval({400, 600, kInf, kInf, kInf, kInf, 200, 800, kInf, kInf});
  EXPECT_TRUE(std::isinf(never.median));
  EXPECT_DOUBLE_EQ(never.lo, 400.0);
  EXPECT_TRUE(std::isinf(never.hi));
}

TEST(MannWhitneyTest, ExactNoOverlap) {
  // No x exceeds any y: U = 0. Under H0 each of the C(10,5) = 252 orderings is
  // equally likely and 1 of them gives U = 0, so p = 2/252 = 0.0079365.
  const MannWhitney r =
      MannWhitneyU(std::vector<double>{1, 2, 3, 4, 5}, std::vector<double>{6, 7, 8, 9, 10});
  EXPECT_TRUE(r.exact);
  EXPECT_DOUBLE_EQ(r.u, 0.0);
  EXPECT_NEAR(r.p, 2.0 / 252.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.a, 0.0);
  EXPECT_DOUBLE_EQ(r.r, -1.0);
  // Swapping the samples mirrors U and the effect size, not p.
  const MannWhitney s =
      MannWhitneyU(std::vector<double>{6, 7, 8, 9, 10}, std::vector<double>{1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(s.u, 25.0);
  EXPECT_NEAR(s.p, r.p, 1e-12);
  EXPECT_DOUBLE_EQ(s.a, 1.0);
}

TEST(MannWhitneyTest, ExactSmallDistribution) {
  // n1 = 3, n2 = 2: the 10 orderings give U = 0..6 with counts 1,1,2,2,2,1,1.
  // x = {1,2,4}, y = {3,5}: only (4,3) counts, U = 1; the larger tail U >= 5
  // holds 2/10, so p = 0.4.
  MannWhitney r = MannWhitneyU(std::vector<double>{1, 2, 4}, std::vector<double>{3, 5});
  EXPECT_TRUE(r.exact);
  EXPECT_DOUBLE_EQ(r.u, 1.0);
  EXPECT_NEAR(r.p, 0.4, 1e-12);
  // x = {1,3,5}, y = {2,4}: U = 3 = n1 n2 / 2, p = min(1, 2 * 6/10) = 1.
  r = MannWhitneyU(std::vector<double>{1, 3, 5}, std::vector<double>{2, 4});
  EXPECT_DOUBLE_EQ(r.u, 3.0);
  EXPECT_DOUBLE_EQ(r.p, 1.0);
}

TEST(MannWhitneyTest, NormalApproximationWithTies) {
  // x = {1,2,2,3}, y = {2,3,4,4}. Mid-ranks: 1 -> 1, the three 2s -> 3, the two
  // 3s -> 5.5, the two 4s -> 7.5. R_x = 1 + 3 + 3 + 5.5 = 12.5, U = 12.5 - 10 = 2.5.
  // Ties: sum(t^3 - t) = 24 + 6 + 6 = 36; var = 16/12 (9 - 36/56) = 11.142857;
  // z = (13.5 - 8 - 0.5) / sqrt(var) = 1.4978617; p = erfc(z / sqrt 2) = 0.1341692.
  const MannWhitney r =
      MannWhitneyU(std::vector<double>{1, 2, 2, 3}, std::vector<double>{2, 3, 4, 4});
  EXPECT_FALSE(r.exact);
  EXPECT_DOUBLE_EQ(r.u, 2.5);
  EXPECT_NEAR(r.p, 0.1341692, 1e-6);
  EXPECT_DOUBLE_EQ(r.a, 2.5 / 16);
  // All values tied: no evidence either way.
  const MannWhitney flat = MannWhitneyU(std::vector<double>{1, 1}, std::vector<double>{1, 1, 1});
  EXPECT_DOUBLE_EQ(flat.p, 1.0);
  EXPECT_DOUBLE_EQ(flat.a, 0.5);
}

TEST(MannWhitneyTest, ExactMatchesBruteForceEnumeration) {
  // Reference: enumerate all C(11, 6) = 462 ways to give 6 of the ranks 1..11
  // to x, count how many give a U at least as extreme as the observed one.
  const std::vector<double> x = {1, 4, 5, 8, 10, 11};
  const std::vector<double> y = {2, 3, 6, 7, 9};
  const MannWhitney r = MannWhitneyU(x, y);
  ASSERT_TRUE(r.exact);
  // U = #(x > y): 1 -> 0, 4 -> 2, 5 -> 2, 8 -> 4, 10 -> 5, 11 -> 5: 18.
  EXPECT_DOUBLE_EQ(r.u, 18.0);
  const double u_max = std::max(r.u, 30 - r.u);
  int total = 0, extreme = 0;
  for (int mask = 0; mask < (1 << 11); ++mask) {
    if (__builtin_popcount(mask) != 6) continue;
    ++total;
    int rank_sum = 0;
    for (int k = 0; k < 11; ++k) rank_sum += (mask >> k & 1) ? k + 1 : 0;
    const double u = rank_sum - 21.0;
    if (std::max(u, 30 - u) >= u_max) ++extreme;
  }
  ASSERT_EQ(total, 462);
  EXPECT_NEAR(r.p, static_cast<double>(extreme) / total, 1e-12);
}

TEST(MannWhitneyTest, LargeSamplesUseTheNormalApproximation) {
  // 40 vs 40 (n1 + n2 > 60): normal path. y = x + 0.5 shifts every value, so
  // U = sum over i of #(y_j < x_i) = 0 + 1 + ... + 39 = 780 of 1600 pairs.
  std::vector<double> x, y;
  for (int i = 0; i < 40; ++i) {
    x.push_back(i);
    y.push_back(i + 0.5);
  }
  const MannWhitney r = MannWhitneyU(x, y);
  EXPECT_FALSE(r.exact);
  EXPECT_DOUBLE_EQ(r.u, 780.0);
  // sd = sqrt(1600 * 81 / 12) = 103.923; z = (820 - 800 - 0.5) / 103.923 = 0.18764;
  // p = 2 (1 - Phi(0.18764)) = 0.85116.
  EXPECT_NEAR(r.p, 0.85116, 1e-4);
}

TEST(WilcoxonSignedRankTest, DarwinsPlantsMatchTheExactReference) {
  // Darwin's cross- minus self-fertilised heights (Fisher 1935), the example of
  // scipy.stats.wilcoxon: W- = ranks of 48 and 67 = 10 + 14 = 24, W+ = 96,
  // exact two-sided p = 0.041259765625 (= 1352 / 32768).
  const std::vector<double> d = {6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75};
  const std::vector<double> zero(d.size(), 0.0);
  const SignedRank r = WilcoxonSignedRank(d, zero);
  EXPECT_TRUE(r.exact);
  EXPECT_EQ(r.n, 15);
  EXPECT_EQ(r.nonzero, 15);
  EXPECT_DOUBLE_EQ(r.w_plus, 96.0);
  EXPECT_DOUBLE_EQ(r.p, 0.041259765625);
  EXPECT_DOUBLE_EQ(r.a, 13.0 / 15);
  EXPECT_DOUBLE_EQ(r.r, (96.0 - 24.0) / 120.0);
  // Swapping the pairs mirrors the statistic, not p.
  const SignedRank s = WilcoxonSignedRank(zero, d);
  EXPECT_DOUBLE_EQ(s.w_plus, 24.0);
  EXPECT_DOUBLE_EQ(s.p, r.p);
  EXPECT_DOUBLE_EQ(s.a, 2.0 / 15);
}

TEST(WilcoxonSignedRankTest, ExactMatchesBruteForceSignFlips) {
  // Under H0 every one of the 2^n sign patterns is equally likely.
  const std::vector<double> x = {3.1, 0.4, 2.2, 5.0, 1.7, 4.6, 0.9, 6.3};
  const std::vector<double> y = {1.0, 1.5, 0.2, 0.1, 2.5, 1.1, 0.0, 0.3};
  const SignedRank r = WilcoxonSignedRank(x, y);
  ASSERT_TRUE(r.exact);
  std::vector<double> d;
  for (size_t i = 0; i < x.size(); ++i) d.push_back(x[i] - y[i]);
  std::vector<double> abs_sorted;
  for (double v : d) abs_sorted.push_back(std::abs(v));
  std::sort(abs_sorted.begin(), abs_sorted.end());
  auto rank = [&](double v) {
    return static_cast<double>(std::find(abs_sorted.begin(), abs_sorted.end(), std::abs(v)) -
                               abs_sorted.begin() + 1);
  };
  double w_obs = 0;
  for (double v : d) w_obs += v > 0 ? rank(v) : 0;
  EXPECT_DOUBLE_EQ(r.w_plus, w_obs);
  const double total = 36, w_max = std::max(w_obs, total - w_obs);
  int extreme = 0;
  for (int mask = 0; mask < 256; ++mask) {
    double w = 0;
    for (int k = 0; k < 8; ++k) w += (mask >> k & 1) ? k + 1 : 0;
    if (std::max(w, total - w) >= w_max) ++extreme;
  }
  EXPECT_NEAR(r.p, extreme / 256.0, 1e-12);
}

TEST(WilcoxonSignedRankTest, ZerosAreDroppedAndTiesUseTheNormalApproximation) {
  // Every pair equal: no evidence either way.
  const std::vector<double> same = {1, 2, 3, 4, 5, 6};
  const SignedRank none = WilcoxonSignedRank(same, same);
  EXPECT_EQ(none.nonzero, 0);
  EXPECT_DOUBLE_EQ(none.p, 1.0);
  EXPECT_DOUBLE_EQ(none.a, 0.5);
  // d = {0, 1, 1, 2, -3, 4, 4, 4}: the zero is dropped (n' = 7); |d| ranks:
  // 1,1 -> 1.5; 2 -> 3; 3 -> 4; 4,4,4 -> 6. W+ = 1.5 + 1.5 + 3 + 18 = 24,
  // W- = 4, total 28. var = 7 * 8 * 15 / 24 - (6 + 24) / 48 = 35 - 0.625 = 34.375;
  // z = (24 - 14 - 0.5) / sqrt(34.375) = 1.620325; p = erfc(z / sqrt 2) = 0.105162.
  const std::vector<double> x = {5, 6, 6, 7, 2, 9, 9, 9};
  const std::vector<double> y = {5, 5, 5, 5, 5, 5, 5, 5};
  const SignedRank r = WilcoxonSignedRank(x, y);
  EXPECT_FALSE(r.exact);
  EXPECT_EQ(r.n, 8);
  EXPECT_EQ(r.nonzero, 7);
  EXPECT_DOUBLE_EQ(r.w_plus, 24.0);
  EXPECT_NEAR(r.p, 0.105162, 1e-6);
  EXPECT_DOUBLE_EQ(r.a, 6.5 / 8);  // 6 larger, 1 tie (1/2), of 8 pairs
  // Mismatched lengths are not a test.
  EXPECT_TRUE(std::isnan(WilcoxonSignedRank(x, std::vector<double>{1, 2}).p));
}

TEST(WilcoxonSignedRankTest, SixPairsAreTheFewestThatCanReachFivePercent) {
  // All differences positive: p = 2 / 2^n, the floor of the exact test.
  for (int n = 4; n <= 7; ++n) {
    std::vector<double> x, y(static_cast<size_t>(n), 0.0);
    for (int i = 1; i <= n; ++i) x.push_back(i);
    const SignedRank r = WilcoxonSignedRank(x, y);
    EXPECT_DOUBLE_EQ(r.p, std::ldexp(2.0, -n)) << n;
    EXPECT_EQ(r.p < 0.05, n >= kMinPairs) << n;
  }
}

// The interquartile mean by its definition: the mass of the sorted sample
// between the 25% and 75% quantiles.
TEST(InterquartileMeanTest, WeighsTheMiddleHalf) {
  EXPECT_DOUBLE_EQ(InterquartileMean({4, 1, 3, 2}), 2.5);  // n % 4 == 0: trim_mean(x, 0.25)
  EXPECT_DOUBLE_EQ(InterquartileMean({8, 1, 2, 3, 4, 5, 6, 7}), 4.5);
  // n = 10: the middle 6, the 3rd and 8th at weight 1/2: (1.5 + 22 + 4) / 5.
  EXPECT_DOUBLE_EQ(InterquartileMean({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}), 5.5);
  EXPECT_DOUBLE_EQ(InterquartileMean({10, 0, 0, 0, 0, 0, 0, 0, 0, 1000}), 0.0);
  // n = 5: [1.25, 3.75): 0.75 x2 + x3 + 0.75 x4 over 2.5.
  EXPECT_DOUBLE_EQ(InterquartileMean({0, 0, 0, 100, 100}), 30.0);
  EXPECT_DOUBLE_EQ(InterquartileMean({7}), 7.0);
  EXPECT_TRUE(std::isnan(InterquartileMean({})));
  // Robust where the mean is not: one wild seed moves the mean, not the IQM.
  EXPECT_DOUBLE_EQ(InterquartileMean({1, 2, 3, 4, 5, 6, 7, 8, 9, 1e6}), 5.5);
}

TEST(InterquartileMeanTest, BootstrapIsSeededAndBracketsTheEstimate) {
  const std::vector<double> x = {3.1, 4.2, 2.2, 5.9, 4.4, 3.8, 4.0, 6.1, 2.9, 3.3};
  const Interval a = BootstrapIqmInterval(x), b = BootstrapIqmInterval(x);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  EXPECT_LE(a.lo, InterquartileMean(x));
  EXPECT_GE(a.hi, InterquartileMean(x));
  EXPECT_GE(a.lo, 2.2);
  EXPECT_LE(a.hi, 6.1);
  const Interval c = BootstrapIqmInterval(x, 0.95, 2000, 7);
  EXPECT_TRUE(c.lo != a.lo || c.hi != a.hi);  // the seed is what fixes it
}

TEST(ProbabilityOfImprovementTest, IsUOverNmWithAStratifiedBootstrap) {
  const std::vector<double> x = {5, 6, 7}, y = {1, 2, 3, 4};
  const Improvement all = ProbabilityOfImprovement(x, y);
  EXPECT_DOUBLE_EQ(all.p, 1.0);
  EXPECT_DOUBLE_EQ(all.ci.lo, 1.0);  // every resample keeps x above y
  EXPECT_DOUBLE_EQ(ProbabilityOfImprovement(y, x).p, 0.0);
  const Improvement same = ProbabilityOfImprovement(x, x);
  EXPECT_DOUBLE_EQ(same.p, 0.5);  // ties count 1/2
  EXPECT_LT(same.ci.lo, 0.5);
  EXPECT_GT(same.ci.hi, 0.5);
  // 2 of the 4 pairs x > y, one tie: (2 + 0.5) / 4.
  EXPECT_DOUBLE_EQ(ProbabilityOfImprovement(std::vector<double>{1, 3}, std::vector<double>{1, 2}).p,
                   (1 + 1 + 0.5 + 0) / 4.0);
  EXPECT_TRUE(std::isnan(ProbabilityOfImprovement(std::vector<double>{}, y).p));
}

// The figures of ../shared/STATS.md: d = 2.02 with 5 seeds per arm, 1.32 with
// 10, 0.74 with 30 (two-sided, alpha 0.05, 80% power).
TEST(SmallestDetectableEffectTest, MatchesTheProjectsSeedTable) {
  EXPECT_NEAR(SmallestDetectableEffect(5, 5), 2.02, 0.005);
  EXPECT_NEAR(SmallestDetectableEffect(10, 10), 1.32, 0.006);
  EXPECT_NEAR(SmallestDetectableEffect(30, 30), 0.74, 0.005);
  EXPECT_GT(SmallestDetectableEffect(10, 5), SmallestDetectableEffect(10, 10));
  EXPECT_TRUE(std::isnan(SmallestDetectableEffect(1, 1)));
}

TEST(DkwTest, HalfWidthIsMassartsConstant) {
  EXPECT_NEAR(DkwHalfWidth(10), std::sqrt(std::log(40.0) / 20), 1e-15);
  EXPECT_NEAR(DkwHalfWidth(10), 0.4295, 1e-4);
  EXPECT_LT(DkwHalfWidth(40), DkwHalfWidth(10));
}

}  // namespace
}  // namespace mmrl::dashboard
