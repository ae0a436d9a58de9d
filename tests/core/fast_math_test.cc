#include "core/util/fast_math.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "core/util/det_math.h"
#include "core/util/rng.h"

namespace mmrl {
namespace {

int64_t UlpDistance(double a, double b) {
  int64_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  return ia > ib ? ia - ib : ib - ia;
}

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

}  // namespace
}  // namespace mmrl
