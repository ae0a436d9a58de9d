// The Gibbs draws of CQ-L and MMRL through FastExpN (core/util/gibbs.h
// FastGibbsWeights, FastSampleGibbs): within the exp's bound of GibbsWeights',
// the maximum's weight exactly 1, one uniform variate per draw.
#include "core/util/gibbs.h"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <limits>

#include "core/hunting/hunting_env.h"
#include "core/util/rng.h"

namespace mmrl::hunting {
namespace {

TEST(FastGibbsWeightsTest, MatchesGibbsWeightsWithinTheExpsBound) {
  // FastExp is within 2 ulp of DetExp (core/util/fast_math.h): each weight
  // within 2 ulp, the sum of five within a few.
  constexpr double kUlp = 0x1p-52;
  Rng rng(11);
  for (int trial = 0; trial < 2000; ++trial) {
    double q[kNumActions];
    for (double& v : q) v = 20 * rng.Uniform() - 10;
    const double beta = trial % 2 ? 1.0 : 3.5;
    double w[kNumActions], w_ref[kNumActions];
    const double sum = FastGibbsWeights(q, kNumActions, beta, w);
    const double sum_ref = GibbsWeights(q, kNumActions, beta, w_ref);
    bool has_one = false;
    for (int k = 0; k < kNumActions; ++k) {
      EXPECT_NEAR(w[k], w_ref[k], 2 * kUlp * w_ref[k]);
      has_one |= w[k] == 1.0;  // the maximum's weight is exactly exp(0)
    }
    EXPECT_TRUE(has_one);
    EXPECT_NEAR(sum, sum_ref, 8 * kUlp * sum_ref);
  }
}

// The weights as n exps of beta (q[k] - max q), summed in k order: what
// GibbsWeightsWith computed before it skipped the maximum's exp.
template <double (*Exp)(double)>
double ReferenceWeights(const double* q, int n, double beta, double* w) {
  double qmax = q[0];
  for (int k = 1; k < n; ++k) qmax = q[k] > qmax ? q[k] : qmax;
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    w[k] = Exp(beta * (q[k] - qmax));
    sum += w[k];
  }
  return sum;
}

// Both exps give exactly 1 at 0, which is why the maximum's needs no exp.
TEST(GibbsWeightsTest, ExpOfZeroIsExactlyOne) {
  EXPECT_EQ(DetExp(0.0), 1.0);
  EXPECT_EQ(FastExp(0.0), 1.0);
}

// The maximum's weight is set to 1 and its exp skipped (core/util/gibbs.h):
// the same bits as n exps, for every n, with ties, and with a non-finite q.
TEST(GibbsWeightsTest, SkippingTheMaximumsExpKeepsTheBitsOfNExps) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  Rng rng(12);
  for (int trial = 0; trial < 4000; ++trial) {
    const int n = 1 + trial % kMaxGibbsActions;
    double q[kMaxGibbsActions];
    for (int k = 0; k < n; ++k) {
      q[k] = 20 * rng.Uniform() - 10;
      if (trial % 3 == 0) q[k] = static_cast<double>(static_cast<int>(q[k] / 4));  // ties
    }
    if (trial % 97 == 0) q[trial % n] = kInf;
    if (trial % 89 == 0) q[trial % n] = -kInf;
    if (trial % 83 == 0) q[trial % n] = std::numeric_limits<double>::quiet_NaN();
    const double beta = trial % 2 ? 1.0 : 3.5;
    double w[kMaxGibbsActions], w_ref[kMaxGibbsActions];
    const auto bits = [](double x) { return std::bit_cast<uint64_t>(x); };
    double sum = GibbsWeights(q, n, beta, w);
    double sum_ref = ReferenceWeights<DetExp>(q, n, beta, w_ref);
    ASSERT_EQ(bits(sum), bits(sum_ref)) << "trial " << trial;
    for (int k = 0; k < n; ++k) ASSERT_EQ(bits(w[k]), bits(w_ref[k])) << "trial " << trial;
    sum = FastGibbsWeights(q, n, beta, w);
    sum_ref = ReferenceWeights<FastExp>(q, n, beta, w_ref);
    ASSERT_EQ(bits(sum), bits(sum_ref)) << "trial " << trial;
    for (int k = 0; k < n; ++k) ASSERT_EQ(bits(w[k]), bits(w_ref[k])) << "trial " << trial;
  }
}

TEST(FastSampleGibbsTest, ConsumesExactlyOneUniform) {
  const double q[kNumActions] = {0.1, -2.0, 3.0, 0.5, 0.0};
  Rng a(13), b(13);
  for (int k = 0; k < 100; ++k) {
    FastSampleGibbs(q, kNumActions, 1.0, a);
    b.Uniform();
  }
  EXPECT_EQ(a.NextU64(), b.NextU64());
}

}  // namespace
}  // namespace mmrl::hunting
