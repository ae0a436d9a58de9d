#include "stats/bernoulli_cs.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/stats/sim.h"

namespace mmrl::stats {
namespace {

using testing::kAlpha;

constexpr double kExact = 1e-12;    // closed-form values
constexpr double kEndpoint = 1e-9;  // interval ends (the root finder's 1e-12, outward)

// M_n(p) by hand: Beta functions as factorials / Gamma(1/2) = sqrt(pi).
TEST(BernoulliCsTest, MixtureMatchesHandComputedValues) {
  // Uniform prior, 3 of 5, p = 1/2: B(4, 3) / B(1, 1) = 3! 2! / 6! = 1/60; p^5 = 1/32.
  EXPECT_NEAR(LogBetaBinomialMixture(3, 5, 0.5, {1, 1}), std::log(32.0 / 60.0), kExact);
  // Jeffreys, 1 of 1, p = 1/2: B(3/2, 1/2) / B(1/2, 1/2) = Gamma(3/2) / Gamma(1/2) = 1/2.
  EXPECT_NEAR(LogBetaBinomialMixture(1, 1, 0.5), std::log(0.5 / 0.5), kExact);
  // Jeffreys, 2 of 2, p = 1/2: B(5/2, 1/2) / pi = (3/4 sqrt(pi) sqrt(pi) / 2) / pi = 3/8.
  EXPECT_NEAR(LogBetaBinomialMixture(2, 2, 0.5), std::log(0.375 / 0.25), kExact);
  // Uniform prior, 0 of 4, p = 0.1: B(1, 5) = 1/5; (0.9)^4.
  EXPECT_NEAR(LogBetaBinomialMixture(0, 4, 0.1, {1, 1}), std::log(0.2 / std::pow(0.9, 4)), kExact);
  // The likelihood of p = 0 after a success is 0: M is infinite.
  EXPECT_EQ(LogBetaBinomialMixture(1, 3, 0.0), INFINITY);
}

TEST(BernoulliCsTest, EndsSolveTheBoundaryEquation) {
  const double log_threshold = std::log(1 / kAlpha);
  for (auto [s, n] : {std::pair{3, 10}, {8, 10}, {6, 10}, {31, 40}, {1, 100}}) {
    const Interval ci = BetaBinomialInterval(s, n, kAlpha);
    SCOPED_TRACE(::testing::Message() << s << "/" << n << ": [" << ci.lo << ", " << ci.hi << "]");
    ASSERT_GT(ci.lo, 0);
    ASSERT_LT(ci.hi, 1);
    EXPECT_NEAR(LogBetaBinomialMixture(s, n, ci.lo), log_threshold, 1e-6);
    EXPECT_NEAR(LogBetaBinomialMixture(s, n, ci.hi), log_threshold, 1e-6);
    // Rounded outward: the ends are (just) excluded, just inside is included.
    EXPECT_GE(LogBetaBinomialMixture(s, n, ci.lo), log_threshold);
    EXPECT_GE(LogBetaBinomialMixture(s, n, ci.hi), log_threshold);
    EXPECT_LT(LogBetaBinomialMixture(s, n, ci.lo + kEndpoint), log_threshold);
    EXPECT_LT(LogBetaBinomialMixture(s, n, ci.hi - kEndpoint), log_threshold);
    // It holds the sample rate (M <= 1 there).
    EXPECT_TRUE(ci.Contains(static_cast<double>(s) / n));
  }
}

TEST(BernoulliCsTest, DegenerateCounts) {
  EXPECT_EQ(BetaBinomialInterval(0, 0, kAlpha).lo, 0);
  EXPECT_EQ(BetaBinomialInterval(0, 0, kAlpha).hi, 1);
  const Interval none = BetaBinomialInterval(0, 10, kAlpha);
  EXPECT_EQ(none.lo, 0);
  EXPECT_LT(none.hi, 0.5);
  const Interval all = BetaBinomialInterval(10, 10, kAlpha);
  EXPECT_EQ(all.hi, 1);
  EXPECT_GT(all.lo, 0.5);
  EXPECT_NEAR(all.lo, 1 - none.hi, kEndpoint);  // the symmetric prior mirrors
}

TEST(BernoulliCsTest, MonotoneInSuccessesAndShrinkingInN) {
  for (int s = 1; s <= 20; ++s) {
    const Interval a = BetaBinomialInterval(s - 1, 20, kAlpha);
    const Interval b = BetaBinomialInterval(s, 20, kAlpha);
    EXPECT_LT(a.lo, b.lo) << s;
    EXPECT_LT(a.hi, b.hi) << s;
  }
  // At a fixed sample rate the interval narrows with n.
  double width = 1;
  for (int n : {10, 20, 40, 80, 160, 320}) {
    const Interval ci = BetaBinomialInterval(n * 7 / 10, n, kAlpha);
    EXPECT_LT(ci.Width(), width) << n;
    width = ci.Width();
  }
  // A smaller alpha gives a wider interval.
  EXPECT_LT(BetaBinomialInterval(7, 10, 0.05).lo, BetaBinomialInterval(7, 10, 0.2).lo);
}

TEST(BernoulliCsTest, RunningIntersectionIsNestedAndMatchesTheClosedForm) {
  BernoulliCs cs(kAlpha, {0.7});
  Rng rng(17);
  Interval previous = cs.interval();
  double lo = 0, hi = 1;
  for (int i = 0; i < 300; ++i) {
    cs.Add(testing::Bernoulli(rng, 0.8));
    const Interval now = cs.interval();
    EXPECT_GE(now.lo, previous.lo);
    EXPECT_LE(now.hi, previous.hi);
    const Interval fresh = BetaBinomialInterval(cs.successes(), cs.n(), kAlpha);
    lo = std::max(lo, fresh.lo);
    hi = std::min(hi, fresh.hi);
    EXPECT_NEAR(now.lo, lo, kEndpoint);
    EXPECT_NEAR(now.hi, hi, kEndpoint);
    // The p-value against p <= 0.7 is below alpha exactly when the interval lies above 0.7.
    EXPECT_EQ(cs.PValueBelow(0.7) <= kAlpha, now.lo >= 0.7 - kEndpoint) << i;
    previous = now;
  }
  EXPECT_GT(cs.interval().lo, 0.7);  // 0.8 vs 0.7 is decided by 300 trials
  EXPECT_GT(cs.PValueAbove(0.7), kAlpha);
}

// Issue 12: coverage >= 1 - alpha over >= 2000 streams, checked at every n:
// a stream counts as covered only if the true p is inside at every n <= 200.
TEST(BernoulliCsTest, CoversTheTrueRateAtEveryNInAtLeast95PercentOfStreams) {
  const double rates[] = {0.05, 0.5, 0.9};
  for (int k = 0; k < 3; ++k) {
    const double p = rates[k];
    int covered = 0;
    for (int stream = 0; stream < testing::kStreams; ++stream) {
      Rng rng = testing::StreamRng(1, k, stream);
      BernoulliCs cs(kAlpha);
      bool ok = true;
      for (int n = 0; n < testing::kStreamLength && ok; ++n) {
        cs.Add(testing::Bernoulli(rng, p));
        ok = cs.interval().Contains(p);
      }
      covered += ok;
    }
    const double coverage = static_cast<double>(covered) / testing::kStreams;
    std::printf("[ calibration ] beta-binomial CS, p = %.2f: coverage %.4f over %d streams\n", p,
                coverage, testing::kStreams);
    EXPECT_GE(coverage, 1 - kAlpha) << "p = " << p;
  }
}

}  // namespace
}  // namespace mmrl::stats
