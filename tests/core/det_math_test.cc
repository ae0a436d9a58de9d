#include "core/util/det_math.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "core/util/rng.h"
#include "tests/core/ulp_distance.h"

namespace mmrl {
namespace {

// Largest error against glibc, in units in the last place. glibc is itself
// within about 0.5 ulp of the true value.
constexpr int64_t kMaxUlps = 2;

TEST(DetMathTest, ExpMatchesLibmWithinTwoUlps) {
  Rng rng(11);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? (2 * rng.Uniform() - 1) * 708 : (2 * rng.Uniform() - 1) * 20;
    ASSERT_LE(UlpDistance(DetExp(x), std::exp(x)), kMaxUlps) << "x = " << x;
  }
}

TEST(DetMathTest, LogMatchesLibmWithinTwoUlps) {
  Rng rng(12);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? std::exp((2 * rng.Uniform() - 1) * 700) : 4 * rng.Uniform() + 1e-300;
    ASSERT_LE(UlpDistance(DetLog(x), std::log(x)), kMaxUlps) << "x = " << x;
  }
  // Subnormal inputs.
  EXPECT_LE(UlpDistance(DetLog(5e-324), std::log(5e-324)), kMaxUlps);
  EXPECT_LE(UlpDistance(DetLog(1e-310), std::log(1e-310)), kMaxUlps);
}

TEST(DetMathTest, SpecialValues) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(DetExp(0.0), 1.0);
  EXPECT_EQ(DetLog(1.0), 0.0);
  EXPECT_EQ(DetExp(-inf), 0.0);
  EXPECT_EQ(DetExp(inf), inf);
  EXPECT_EQ(DetExp(710.0), inf);
  EXPECT_EQ(DetExp(-746.0), 0.0);
  EXPECT_TRUE(std::isnan(DetExp(std::nan(""))));
  EXPECT_EQ(DetLog(0.0), -inf);
  EXPECT_EQ(DetLog(inf), inf);
  EXPECT_TRUE(std::isnan(DetLog(-1.0)));
  EXPECT_TRUE(std::isnan(DetLog(std::nan(""))));
  EXPECT_NEAR(DetLog(2.0), 0.69314718055994530942, 1e-16);
}

TEST(DetMathTest, ExpAndLogAreInverses) {
  Rng rng(13);
  for (int i = 0; i < 10000; ++i) {
    const double x = (2 * rng.Uniform() - 1) * 50;
    EXPECT_NEAR(DetLog(DetExp(x)), x, 4e-15 * std::max(1.0, std::fabs(x)));
  }
}

TEST(DetMathTest, SinCosMatchLibmWithinTwoUlps) {
  Rng rng(14);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? (2 * rng.Uniform() - 1) * 100 : (2 * rng.Uniform() - 1) * 4;
    ASSERT_LE(UlpDistance(DetSin(x), std::sin(x)), kMaxUlps) << "x = " << x;
    ASSERT_LE(UlpDistance(DetCos(x), std::cos(x)), kMaxUlps) << "x = " << x;
  }
  EXPECT_EQ(DetSin(0.0), 0.0);
  EXPECT_EQ(DetCos(0.0), 1.0);
  EXPECT_TRUE(std::isnan(DetSin(std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(std::isnan(DetCos(std::nan(""))));
}

TEST(DetMathTest, AtanMatchesLibmWithinTwoUlps) {
  Rng rng(15);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 3 == 0 ? (2 * rng.Uniform() - 1) * 1e4 : (2 * rng.Uniform() - 1) * 3;
    ASSERT_LE(UlpDistance(DetAtan(x), std::atan(x)), kMaxUlps) << "x = " << x;
  }
  EXPECT_EQ(DetAtan(0.0), 0.0);
  EXPECT_EQ(DetAtan(1e300), std::atan(1e300));
  EXPECT_TRUE(std::isnan(DetAtan(std::nan(""))));
}

}  // namespace
}  // namespace mmrl
