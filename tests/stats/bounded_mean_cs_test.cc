// The two confidence sequences for a bounded mean: betting (BettingCs) and
// empirical Bernstein (EmpiricalBernsteinCs).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "stats/betting_cs.h"
#include "stats/empirical_bernstein_cs.h"
#include "tests/stats/sim.h"

namespace mmrl::stats {
namespace {

using testing::kAlpha;

// The calibration cases: Beta(a, b) rescaled to [lo, hi], and a Bernoulli
// stream (the hardest bounded case: all mass at the ends).
struct Case {
  const char* name;
  double a, b;  // Beta shape; a = 0 means Bernoulli(b)
  double lo, hi;
  double Mean() const { return lo + (hi - lo) * (a == 0 ? b : a / (a + b)); }
  double Draw(Rng& rng) const {
    const double u = a == 0 ? (testing::Bernoulli(rng, b) ? 1.0 : 0.0) : testing::Beta(rng, a, b);
    return lo + (hi - lo) * u;
  }
};
const Case kCases[] = {
    {"Beta(2,5) on [0,1]", 2, 5, 0, 1},
    {"Beta(0.5,0.5) on [-1,3]", 0.5, 0.5, -1, 3},
    {"Beta(8,1) on [0,100]", 8, 1, 0, 100},
    {"Bernoulli(0.1) on [0,1]", 0, 0.1, 0, 1},
};

template <class Cs, class Options>
double Coverage(const Case& c, uint64_t test, int case_index, Options options) {
  const double mean = c.Mean();
  int covered = 0;
  for (int stream = 0; stream < testing::kStreams; ++stream) {
    Rng rng = testing::StreamRng(test, case_index, stream);
    Cs cs(options);
    bool ok = true;
    for (int n = 0; n < testing::kStreamLength && ok; ++n) {
      cs.Add(c.Draw(rng));
      ok = cs.interval().Contains(mean);
    }
    covered += ok;
  }
  return static_cast<double>(covered) / testing::kStreams;
}

// Issue 12: coverage >= 1 - alpha over 2000 streams, the true mean inside at
// every n <= 200 for a stream to count.
TEST(BettingCsTest, CoversTheTrueMeanAtEveryNInAtLeast95PercentOfStreams) {
  for (int k = 0; k < 4; ++k) {
    const Case& c = kCases[k];
    const double coverage =
        Coverage<BettingCs>(c, 2, k, BettingCsOptions{.lo = c.lo, .hi = c.hi, .alpha = kAlpha});
    std::printf("[ calibration ] betting CS, %s: coverage %.4f over %d streams\n", c.name, coverage,
                testing::kStreams);
    EXPECT_GE(coverage, 1 - kAlpha) << c.name;
  }
}

TEST(EmpiricalBernsteinCsTest, CoversTheTrueMeanAtEveryNInAtLeast95PercentOfStreams) {
  for (int k = 0; k < 4; ++k) {
    const Case& c = kCases[k];
    const double coverage = Coverage<EmpiricalBernsteinCs>(
        c, 3, k, EmpiricalBernsteinCsOptions{.lo = c.lo, .hi = c.hi, .alpha = kAlpha});
    std::printf("[ calibration ] empirical-Bernstein CS, %s: coverage %.4f over %d streams\n",
                c.name, coverage, testing::kStreams);
    EXPECT_GE(coverage, 1 - kAlpha) << c.name;
  }
}

std::vector<double> FixedStream(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> x;
  for (int i = 0; i < n; ++i) x.push_back(testing::Beta(rng, 3, 4));
  return x;
}

TEST(BettingCsTest, NestedShrinkingAndHoldsTheSampleMean) {
  BettingCs cs({.lo = 0, .hi = 1, .thresholds = {0.3}});
  EXPECT_EQ(cs.interval().lo, 0);
  EXPECT_EQ(cs.interval().hi, 1);
  Interval previous = cs.interval();
  for (double x : FixedStream(400, 5)) {
    cs.Add(x);
    const Interval now = cs.interval();
    EXPECT_GE(now.lo, previous.lo);
    EXPECT_LE(now.hi, previous.hi);
    EXPECT_TRUE(now.Contains(cs.mean())) << cs.n() << " " << cs.mean();
    previous = now;
  }
  EXPECT_LT(cs.interval().Width(), 0.15);  // 400 draws of Beta(3, 4): sd 0.17
  EXPECT_GT(cs.interval().lo, 0.3);
  EXPECT_LE(cs.PValueBelow(0.3), kAlpha);  // decided: the mean 3/7 is above 0.3
  EXPECT_EQ(cs.PValueAbove(0.3), 1);
}

// The grid is rounded outward: a coarse grid's interval contains a fine one's
// and is at most two coarse steps wider per side.
TEST(BettingCsTest, GridResolutionRoundsOutward) {
  BettingCs coarse({.lo = -2, .hi = 2, .grid = 200});
  BettingCs fine({.lo = -2, .hi = 2, .grid = 4000});
  for (double x : FixedStream(150, 9)) {
    coarse.Add(4 * x - 2);
    fine.Add(4 * x - 2);
    const Interval c = coarse.interval(), f = fine.interval();
    EXPECT_LE(c.lo, f.lo + 1e-12);
    EXPECT_GE(c.hi, f.hi - 1e-12);
    EXPECT_LT(f.lo - c.lo, 2 * 4.0 / 200);
    EXPECT_LT(c.hi - f.hi, 2 * 4.0 / 200);
  }
}

// A p-value below alpha is the interval lying beyond the threshold (to the
// grid's resolution); the exact p-value and the grid agree.
TEST(BettingCsTest, PValuesAgreeWithTheInterval) {
  const std::vector<double> thresholds = {0.2, 0.35, 0.4, 0.5, 0.6};
  BettingCs cs({.lo = 0, .hi = 1, .grid = 1000, .thresholds = thresholds});
  const double step = 1.0 / 1000;
  for (double x : FixedStream(300, 11)) {
    cs.Add(x);
    const Interval ci = cs.interval();
    for (double c : thresholds) {
      if (ci.lo > c + step) {
        EXPECT_LE(cs.PValueBelow(c), kAlpha) << c << " n=" << cs.n();
      }
      if (ci.lo < c - step) {
        EXPECT_GT(cs.PValueBelow(c), kAlpha) << c << " n=" << cs.n();
      }
      if (ci.hi < c - step) {
        EXPECT_LE(cs.PValueAbove(c), kAlpha) << c << " n=" << cs.n();
      }
      if (ci.hi > c + step) {
        EXPECT_GT(cs.PValueAbove(c), kAlpha) << c << " n=" << cs.n();
      }
    }
  }
}

TEST(BettingCsTest, ConstantDataAndThresholdsOutsideTheBounds) {
  BettingCs cs({.lo = 0, .hi = 10, .thresholds = {-1, 11, 4}});
  for (int i = 0; i < 100; ++i) cs.Add(4);
  EXPECT_TRUE(cs.interval().Contains(4));
  EXPECT_LT(cs.interval().Width(), 2.0);
  EXPECT_EQ(cs.PValueBelow(-1), 0);  // no mean lies below lo
  EXPECT_EQ(cs.PValueAbove(11), 0);
  EXPECT_EQ(cs.PValueBelow(11), 1);
  EXPECT_GT(cs.PValueBelow(4), kAlpha);  // the true mean itself is never rejected
  EXPECT_GT(cs.PValueAbove(4), kAlpha);
}

TEST(BettingCsTest, TighterThanEmpiricalBernstein) {
  BettingCs betting({.lo = 0, .hi = 1});
  EmpiricalBernsteinCs eb({.lo = 0, .hi = 1});
  for (double x : FixedStream(200, 13)) {
    betting.Add(x);
    eb.Add(x);
  }
  EXPECT_LT(betting.interval().Width(), eb.interval().Width());
}

TEST(EmpiricalBernsteinCsTest, NestedShrinkingAndPValues) {
  EmpiricalBernsteinCs cs({.lo = 0, .hi = 1, .thresholds = {0.3, 0.6}});
  Interval previous = cs.interval();
  for (double x : FixedStream(400, 5)) {
    cs.Add(x);
    const Interval now = cs.interval();
    EXPECT_GE(now.lo, previous.lo);
    EXPECT_LE(now.hi, previous.hi);
    // Exact (no grid): p <= alpha iff the interval lies beyond the threshold.
    EXPECT_EQ(cs.PValueBelow(0.3) <= kAlpha, now.lo >= 0.3 - 1e-12) << cs.n();
    EXPECT_EQ(cs.PValueAbove(0.6) <= kAlpha, now.hi <= 0.6 + 1e-12) << cs.n();
    previous = now;
  }
  EXPECT_GT(cs.interval().lo, 0.3);
  EXPECT_LT(cs.interval().hi, 0.6);
}

}  // namespace
}  // namespace mmrl::stats
