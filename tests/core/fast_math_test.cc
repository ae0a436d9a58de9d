#include "core/util/fast_math.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "core/util/det_math.h"
#include "core/util/rng.h"
#include "tests/core/ulp_distance.h"

namespace mmrl {
namespace {

// The bounds the header states (and the code comments that use it cite).
TEST(FastMathTest, ExpIsWithinTwoUlpsOfDetExp) {
  Rng rng(21);
  int64_t worst = 0;
  for (int i = 0; i < 1000000; ++i) {
    const double x = i % 2 ? (2 * rng.Uniform() - 1) * 706 : -30 * rng.Uniform();
    worst = std::max(worst, UlpDistance(FastExp(x), DetExp(x)));
    ASSERT_LE(UlpDistance(FastExp(x), DetExp(x)), 2) << "x = " << x;
  }
  EXPECT_GT(worst, 0);           // Estrin's scheme does round differently somewhere
  EXPECT_EQ(FastExp(0.0), 1.0);  // eq 21's module at the maximum relies on it
}

TEST(FastMathTest, ExpOutsideTheFastRangeIsDetExp) {
  for (const double x : {-800.0, -745.5, -720.0, 708.0, 709.9, 800.0}) {
    EXPECT_EQ(FastExp(x), DetExp(x)) << "x = " << x;
  }
  EXPECT_TRUE(std::isnan(FastExp(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_EQ(FastExp(std::numeric_limits<double>::infinity()),
            std::numeric_limits<double>::infinity());
  EXPECT_EQ(FastExp(-std::numeric_limits<double>::infinity()), 0.0);
}

TEST(FastMathTest, LanesGiveTheScalarBits) {
  Rng rng(22);
  double x[11], out[11];
  for (int rep = 0; rep < 20000; ++rep) {
    for (double& v : x) v = (2 * rng.Uniform() - 1) * (rep % 2 ? 706 : 5);
    if (rep % 97 == 0) x[rep % 11] = 900;  // one argument out of range: every lane still right
    FastExpN(x, out, 11);
    for (int j = 0; j < 11; ++j) ASSERT_EQ(out[j], FastExp(x[j])) << "x = " << x[j];
  }
}

// Against e^x itself (long double expl): DetExp's ~1 ulp and FastExp's 2 ulp
// from it, as a relative error below 3 x 2^-52.
TEST(FastMathTest, ExpsRelativeErrorIsBelowThreeTimesTwoToMinus52) {
  Rng rng(7);
  for (double scale : {0.35, 2.0, 40.0, 706.0}) {
    double worst = 0;
    for (int i = 0; i < 100000; ++i) {
      const double x = (2 * rng.Uniform() - 1) * scale;
      const long double want = std::exp(static_cast<long double>(x));
      worst = std::max(worst, static_cast<double>(std::fabs((FastExp(x) - want) / want)));
    }
    EXPECT_LT(worst, 3 * 0x1p-52) << "scale " << scale;
  }
}

// The same argument gives the same bits in every lane of every group of four,
// the rest alone, for every count up to 48 (3 x 16 modules of CQ-L's batch),
// and in place: a run's numbers do not depend on how its module count groups.
TEST(FastMathTest, ALanesBitsDoNotDependOnItsPositionOrTheCount) {
  Rng rng(9);
  double x[48], alone[48];
  for (int i = 0; i < 48; ++i) {
    x[i] = (2 * rng.Uniform() - 1) * 30;
    alone[i] = FastExp(x[i]);
  }
  for (int n = 1; n <= 48; ++n) {
    double out[48], in_place[48];
    std::memcpy(in_place, x, sizeof x);
    FastExpN(x, out, n);
    FastExpN(in_place, in_place, n);
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(out[i], alone[i]) << "n = " << n << ", i = " << i;
      ASSERT_EQ(in_place[i], alone[i]) << "n = " << n << ", i = " << i;
    }
  }
}

TEST(FastMathTest, SinCosAreWithinOneUlpOfDetSinCos) {
  Rng rng(23);
  for (int i = 0; i < 1000000; ++i) {
    const double x = (2 * rng.Uniform() - 1) * (i % 2 ? 100 : 4);
    double s, c, ds, dc;
    FastSinCos(x, &s, &c);
    DetSinCos(x, &ds, &dc);
    ASSERT_LE(UlpDistance(s, ds), 1) << "x = " << x;
    ASSERT_LE(UlpDistance(c, dc), 1) << "x = " << x;
    ASSERT_EQ(FastSin(x), s) << "x = " << x;
    ASSERT_EQ(FastCos(x), c) << "x = " << x;
  }
  double s, c;
  FastSinCos(std::numeric_limits<double>::infinity(), &s, &c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  EXPECT_TRUE(std::isnan(FastSin(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_EQ(FastSin(0.0), 0.0);
  EXPECT_EQ(FastCos(0.0), 1.0);
}

// The short paths (no reduction below kNoReductionLimit, k = +-2 known
// between kTopLow and kTopHigh) give the bits of the reduced path: over the
// ranges, at their edges and at -0.
TEST(FastMathTest, SmallAndTopAnglesSkipTheReductionWithTheSameBits) {
  using internal::CosKernelEstrin;
  using internal::SinKernelEstrin;
  const auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  Rng rng(29);
  std::vector<double> xs = {0.0,
                            -0.0,
                            kNoReductionLimit,
                            -kNoReductionLimit,
                            std::nextafter(kNoReductionLimit, 0.0),
                            -std::nextafter(kNoReductionLimit, 0.0),
                            1e-300,
                            -5e-324};
  for (const double e : {kTopLow, kTopHigh}) {
    for (const double x : {e, std::nextafter(e, 0.0), std::nextafter(e, 10.0)}) {
      xs.push_back(x);
      xs.push_back(-x);
    }
  }
  for (int i = 0; i < 1000000; ++i) xs.push_back((2 * rng.Uniform() - 1) * kNoReductionLimit);
  for (int i = 0; i < 1000000; ++i) xs.push_back((2 * rng.Uniform() - 1) * 4.5);
  int differ = 0;
  for (const double x : xs) {
    double s, c, rs, rc;
    FastSinCos(x, &s, &c);
    internal::SinCosWith<SinKernelEstrin, CosKernelEstrin>(x, &rs, &rc);
    const double rsin = internal::SinWith<SinKernelEstrin, CosKernelEstrin>(x);
    const double rcos = internal::CosWith<SinKernelEstrin, CosKernelEstrin>(x);
    if (!same(s, rs) || !same(c, rc) || !same(FastSin(x), rsin) || !same(FastCos(x), rcos)) {
      ++differ;
    }
  }
  EXPECT_EQ(differ, 0);
  // The limit leaves room below pi/4: its multiple of 2/pi rounds to k = 0.
  EXPECT_LT(kNoReductionLimit * 6.36619772367581382433e-01, 0.5);
  EXPECT_GT(kTopLow * 6.36619772367581382433e-01, 1.5);
  EXPECT_LT(kTopHigh * 6.36619772367581382433e-01, 2.5);
}

}  // namespace
}  // namespace mmrl
