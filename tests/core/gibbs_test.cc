// The Gibbs draws of CQ-L and MMRL through FastExpN (core/util/gibbs.h
// FastGibbsWeights, FastSampleGibbs): within the exp's bound of GibbsWeights',
// the maximum's weight exactly 1, one uniform variate per draw.
#include "core/util/gibbs.h"

#include <gtest/gtest.h>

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
