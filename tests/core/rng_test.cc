// Tests of core/util/rng.h: SplitMix64 and xoshiro256** against their
// published definitions, determinism, the ranges and moments of the uniform,
// integer and normal transforms, and the independence of derived streams.
#include "core/util/rng.h"

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include <gtest/gtest.h>

namespace mmrl {
namespace {

// A statistic is accepted within this many standard errors of its expectation.
// With fixed seeds the tests are deterministic; the bound only has to hold for
// a correct generator with overwhelming probability.
constexpr double kSigmaBound = 5.0;

// The reference sequence of SplitMix64 from state 0 (Steele, Lea & Flood 2014;
// the values every published implementation reproduces).
TEST(SplitMix64Test, MatchesReferenceSequenceFromZero) {
  uint64_t state = 0;
  EXPECT_EQ(SplitMix64(state), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(SplitMix64(state), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(SplitMix64(state), 0x06C45D188009454FULL);
  EXPECT_EQ(SplitMix64(state), 0xF88BB8A8724C81ECULL);
  EXPECT_EQ(state, 4 * 0x9E3779B97F4A7C15ULL);  // the Weyl sequence advances the state
}

// xoshiro256** as published by Blackman & Vigna (2018), written out here
// independently of the class under test, seeded the way Rng documents it.
class ReferenceXoshiro {
 public:
  explicit ReferenceXoshiro(uint64_t seed) {
    uint64_t sm = seed;
    for (uint64_t& w : s_) w = SplitMix64(sm);
  }
  uint64_t Next() {
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

TEST(RngTest, NextU64MatchesReferenceXoshiro256StarStar) {
  for (uint64_t seed : {0ULL, 1ULL, 42ULL, 0xFFFFFFFFFFFFFFFFULL}) {
    Rng rng(seed);
    ReferenceXoshiro ref(seed);
    for (int k = 0; k < 1000; ++k) ASSERT_EQ(rng.NextU64(), ref.Next()) << "seed " << seed;
  }
}

TEST(RngTest, SameSeedGivesSameSequence) {
  Rng a(12345), b(12345);
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(a.NextU64(), b.NextU64());
    ASSERT_EQ(a.Uniform(), b.Uniform());
    ASSERT_EQ(a.UniformInt(48), b.UniformInt(48));
    ASSERT_EQ(a.Normal(), b.Normal());
  }
}

TEST(RngTest, DifferentSeedsGiveDifferentSequences) {
  Rng a(1), b(2);
  int equal = 0;
  for (int k = 0; k < 1000; ++k) equal += a.NextU64() == b.NextU64();
  EXPECT_EQ(equal, 0);
}

TEST(RngTest, CopiedEngineContinuesIdentically) {
  Rng a(7);
  for (int k = 0; k < 10; ++k) a.NextU64();
  Rng b = a;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(a.NextU64(), b.NextU64());
}

TEST(RngTest, UniformIsInHalfOpenUnitIntervalWithUniformMoments) {
  constexpr int kDraws = 200000;
  Rng rng(3);
  double sum = 0, sum_sq = 0;
  int below_half = 0;
  for (int k = 0; k < kDraws; ++k) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum_sq += u * u;
    below_half += u < 0.5;
  }
  const double mean = sum / kDraws;
  const double var = sum_sq / kDraws - mean * mean;
  // mean of U(0,1): 1/2 with sd sqrt(1/12); variance 1/12, the sd of u^2 is sqrt(4/45).
  EXPECT_NEAR(mean, 0.5, kSigmaBound * std::sqrt(1.0 / 12 / kDraws));
  EXPECT_NEAR(var, 1.0 / 12, kSigmaBound * std::sqrt(4.0 / 45 / kDraws));
  EXPECT_NEAR(below_half, kDraws / 2, kSigmaBound * std::sqrt(0.25 * kDraws));
}

TEST(RngTest, UniformUsesTheTop53Bits) {
  // Uniform() is (NextU64() >> 11) * 2^-53: exactly a multiple of 2^-53.
  Rng a(99), b(99);
  for (int k = 0; k < 1000; ++k) {
    const double u = a.Uniform();
    const uint64_t bits = b.NextU64() >> 11;
    ASSERT_EQ(u, static_cast<double>(bits) * 0x1.0p-53);
  }
}

TEST(RngTest, UniformIntOfOneIsAlwaysZero) {
  Rng rng(5);
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(rng.UniformInt(1), 0u);
}

TEST(RngTest, UniformIntStaysInRangeForSmallAndHugeBounds) {
  Rng rng(6);
  for (uint32_t n : {2u, 3u, 5u, 7u, 48u, 49u, 1000003u, 0x80000001u, 0xFFFFFFFFu}) {
    for (int k = 0; k < 2000; ++k) ASSERT_LT(rng.UniformInt(n), n) << "n = " << n;
  }
}

// Chi-square goodness of fit of UniformInt(n) for a few n: the statistic has
// mean n-1 and sd sqrt(2(n-1)).
TEST(RngTest, UniformIntIsUnbiased) {
  Rng rng(8);
  for (uint32_t n : {2u, 5u, 7u, 48u}) {
    const int draws = 2000 * static_cast<int>(n);
    std::vector<int> counts(n, 0);
    for (int k = 0; k < draws; ++k) ++counts[rng.UniformInt(n)];
    const double expected = static_cast<double>(draws) / n;
    double chi2 = 0;
    for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
    const double df = n - 1.0;
    EXPECT_LT(chi2, df + kSigmaBound * std::sqrt(2 * df)) << "n = " << n;
  }
}

// n = 3 * 2^30 is a bound for which both shortcuts are visibly biased. A
// modulo reduction x % n of 32 random bits puts half of the mass on
// [0, 2^30) instead of a third. A multiply-shift floor(x n / 2^32) without
// Lemire's rejection step gives the outputs k = 0 (mod 3) two preimages and
// the others one, so P(k = 0 mod 3) would be 1/2 instead of 1/3.
TEST(RngTest, UniformIntHasNoBiasForHugeBound) {
  constexpr int kDraws = 100000;
  constexpr uint32_t kN = 0xC0000000u;  // 3 * 2^30
  Rng rng(9);
  int low = 0, multiple_of_three = 0;
  for (int k = 0; k < kDraws; ++k) {
    const uint32_t x = rng.UniformInt(kN);
    low += x < (1u << 30);
    multiple_of_three += x % 3 == 0;
  }
  const double tol = kSigmaBound * std::sqrt(kDraws * (1 / 3.0) * (2 / 3.0));
  EXPECT_NEAR(low, kDraws / 3.0, tol);
  EXPECT_NEAR(multiple_of_three, kDraws / 3.0, tol);
}

TEST(RngTest, NormalHasStandardMoments) {
  constexpr int kDraws = 200000;
  Rng rng(10);
  double sum = 0, sum_sq = 0, sum_4 = 0;
  int within_one = 0;
  for (int k = 0; k < kDraws; ++k) {
    const double z = rng.Normal();
    ASSERT_TRUE(std::isfinite(z));
    sum += z;
    sum_sq += z * z;
    sum_4 += z * z * z * z;
    within_one += std::abs(z) < 1.0;
  }
  const double mean = sum / kDraws;
  const double var = sum_sq / kDraws - mean * mean;
  EXPECT_NEAR(mean, 0.0, kSigmaBound / std::sqrt(kDraws));
  // Var(z^2) = E z^4 - 1 = 2; Var(z^4) = 105 - 9 = 96.
  EXPECT_NEAR(var, 1.0, kSigmaBound * std::sqrt(2.0 / kDraws));
  EXPECT_NEAR(sum_4 / kDraws, 3.0, kSigmaBound * std::sqrt(96.0 / kDraws));
  const double p1 = std::erf(1 / std::sqrt(2.0));  // P(|z| < 1) = 0.6827
  EXPECT_NEAR(within_one, p1 * kDraws, kSigmaBound * std::sqrt(kDraws * p1 * (1 - p1)));
}

TEST(DeriveSeedTest, IsAPureFunction) {
  static_assert(DeriveSeed(1, kStreamEnv) == DeriveSeed(1, kStreamEnv));
  EXPECT_EQ(DeriveSeed(123, 4), DeriveSeed(123, 4));
}

TEST(DeriveSeedTest, DistinctStreamsAndSeedsGiveDistinctSeeds) {
  std::set<uint64_t> seen;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    for (uint64_t stream = 0; stream < 20; ++stream) seen.insert(DeriveSeed(seed, stream));
  }
  EXPECT_EQ(seen.size(), 50u * 20u);
  EXPECT_NE(DeriveSeed(1, kStreamEnv), DeriveSeed(1, kStreamAgent));
  // Neither argument is passed through: the derived seed differs from both.
  EXPECT_NE(DeriveSeed(1, kStreamEnv), 1u);
  EXPECT_NE(DeriveSeed(0, 0), 0u);
}

// The env and agent streams of one run seed, and the same stream of adjacent
// run seeds, are uncorrelated: the empirical correlation of their uniforms is
// within a few standard errors (1/sqrt(N)) of 0, and they never coincide.
TEST(DeriveSeedTest, DerivedStreamsAreUncorrelated) {
  constexpr int kDraws = 50000;
  const std::pair<uint64_t, uint64_t> pairs[] = {
      {DeriveSeed(1, kStreamEnv), DeriveSeed(1, kStreamAgent)},
      {DeriveSeed(1, kStreamEnv), DeriveSeed(2, kStreamEnv)},
      {DeriveSeed(0, 0), DeriveSeed(0, 1)}};
  for (const auto& [sa, sb] : pairs) {
    Rng a(sa), b(sb);
    double sab = 0;
    int equal = 0;
    for (int k = 0; k < kDraws; ++k) {
      const uint64_t x = a.NextU64(), y = b.NextU64();
      equal += x == y;
      // Centred uniforms have variance 1/12: correlation = 12 E[(u-1/2)(v-1/2)].
      sab += ((x >> 11) * 0x1.0p-53 - 0.5) * ((y >> 11) * 0x1.0p-53 - 0.5);
    }
    EXPECT_EQ(equal, 0);
    EXPECT_NEAR(12 * sab / kDraws, 0.0, kSigmaBound / std::sqrt(kDraws));
  }
}

}  // namespace
}  // namespace mmrl
