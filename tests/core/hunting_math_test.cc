// The Estrin exp of the modular hunting agents (core/hunting/hunting_math.h):
// its error bound against long double expl, its special values (DetExp's,
// outside +-706), and that a lane's result does not depend on where in the
// batch it is (a run's numbers must not depend on the module count's
// grouping into registers); the Gibbs weights through it.
#include "core/hunting/hunting_math.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "core/hunting/hunting_env.h"
#include "core/util/det_math.h"
#include "core/util/gibbs.h"
#include "core/util/rng.h"

namespace mmrl::hunting {
namespace {

// The header's bound: a relative error below 1.5 * 2^-52 (measured: 1.0 * 2^-52).
constexpr double kRelBound = 1.5 * 0x1p-52;

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

std::vector<double> Arguments(int count, double scale, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> x(count);
  for (double& v : x) v = (2 * rng.Uniform() - 1) * scale;
  return x;
}

TEST(EstrinExpNTest, RelativeErrorIsWithinTheBound) {
  for (double scale : {0.35, 2.0, 40.0, 706.0}) {
    const std::vector<double> x = Arguments(100000, scale, 7);
    std::vector<double> out(x.size());
    EstrinExpN(x.data(), out.data(), static_cast<int>(x.size()));
    double worst = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      const long double want = std::exp(static_cast<long double>(x[i]));
      const double rel = static_cast<double>(std::fabs((out[i] - want) / want));
      worst = std::max(worst, rel);
    }
    EXPECT_LT(worst, kRelBound) << "scale " << scale;
    // Not DetExp under another name: the two differ in the last bit somewhere.
    int differ = 0;
    for (size_t i = 0; i < x.size(); ++i) differ += out[i] != DetExp(x[i]);
    EXPECT_GT(differ, 0) << "scale " << scale;
  }
}

TEST(EstrinExpNTest, ExactWhereTheSeriesIsExact) {
  const double x[4] = {0.0, -0.0, 0.0, 0.0};
  double out[4];
  EstrinExpN(x, out, 4);
  for (double v : out) EXPECT_EQ(v, 1.0);  // the largest Gibbs weight and prior stay 1
}

TEST(EstrinExpNTest, OutOfRangeGroupsTakeDetExp) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> x = {-706.5, 709.7, 709.8, -745.0, -746.0, inf,
                                 -inf,   -1e6,  800.0, -720.0, 0.5,    std::nan("")};
  for (size_t n = 1; n <= x.size(); ++n) {
    std::vector<double> out(n);
    EstrinExpN(x.data(), out.data(), static_cast<int>(n));
    for (size_t i = 0; i < n; ++i) {
      // Every group of four (or two) here holds an argument beyond +-706.
      EXPECT_EQ(Bits(out[i]), Bits(DetExp(x[i]))) << "x = " << x[i] << ", n = " << n;
    }
  }
  double big[1] = {710.0};
  EstrinExpN(big, big, 1);
  EXPECT_EQ(big[0], inf);
  double nan[1] = {std::nan("")};
  EstrinExpN(nan, nan, 1);
  EXPECT_TRUE(std::isnan(nan[0]));
}

// The same argument gives the same bits in every lane of every group (four,
// two, the last one alone), for every count up to 48 (3 x 16 modules of
// CQ-L's batch), and in place.
TEST(EstrinExpNTest, ALanesBitsDoNotDependOnItsPositionOrTheCount) {
  const std::vector<double> x = Arguments(48, 30.0, 9);
  std::vector<double> alone(x.size());
  for (size_t i = 0; i < x.size(); ++i) EstrinExpN(&x[i], &alone[i], 1);
  for (int n = 1; n <= 48; ++n) {
    std::vector<double> out(n), in_place(x.begin(), x.begin() + n);
    EstrinExpN(x.data(), out.data(), n);
    EstrinExpN(in_place.data(), in_place.data(), n);
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(Bits(out[i]), Bits(alone[i])) << "n = " << n << ", i = " << i;
      ASSERT_EQ(Bits(in_place[i]), Bits(alone[i])) << "n = " << n << ", i = " << i;
    }
  }
}

TEST(EstrinGibbsWeightsTest, MatchesGibbsWeightsWithinTheBound) {
  Rng rng(11);
  for (int trial = 0; trial < 2000; ++trial) {
    double q[kNumActions];
    for (double& v : q) v = 20 * rng.Uniform() - 10;
    const double beta = trial % 2 ? 1.0 : 3.5;
    double w[kNumActions], w_ref[kNumActions];
    const double sum = EstrinGibbsWeights(q, kNumActions, beta, w);
    const double sum_ref = GibbsWeights(q, kNumActions, beta, w_ref);
    bool has_one = false;
    for (int k = 0; k < kNumActions; ++k) {
      EXPECT_NEAR(w[k], w_ref[k], 4 * kRelBound * w_ref[k]);
      has_one |= w[k] == 1.0;  // the maximum's weight is exactly exp(0)
    }
    EXPECT_TRUE(has_one);
    EXPECT_NEAR(sum, sum_ref, 8 * kRelBound * sum_ref);
  }
}

TEST(EstrinSampleGibbsTest, ConsumesExactlyOneUniform) {
  const double q[kNumActions] = {0.1, -2.0, 3.0, 0.5, 0.0};
  Rng a(13), b(13);
  for (int k = 0; k < 100; ++k) {
    EstrinSampleGibbs(q, kNumActions, 1.0, a);
    b.Uniform();
  }
  EXPECT_EQ(a.NextU64(), b.NextU64());
}

}  // namespace
}  // namespace mmrl::hunting
