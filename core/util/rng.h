// Random numbers that are bit-identical on every machine with this toolchain.
//
// `std::` distributions are implementation-defined, so mmrl-farm draws all of
// its randomness through this header: xoshiro256** (Blackman & Vigna 2018)
// seeded by SplitMix64, and our own transforms to uniform, integer and normal
// variates. A run owns its engines; nothing here is shared between threads.
//
// Seeds are derived, never shared: every random stream of a run is
// `Rng(DeriveSeed(run_seed, kStreamX))`, so adding a stream never shifts the
// numbers another stream draws, and two agents run with the same seed see the
// same sequence of trials (common random numbers for paired comparisons).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/util/det_math.h"

namespace mmrl {

// One step of SplitMix64 (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
constexpr uint64_t SplitMix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The seed of stream `stream` of a run seeded with `seed`: the one mixing
// function through which every engine of a run is seeded.
constexpr uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
  uint64_t s = seed;
  uint64_t a = SplitMix64(s);
  uint64_t t = stream ^ a;
  return SplitMix64(t);
}

// Stream identifiers of a run (append only: changing one changes results).
inline constexpr uint64_t kStreamEnv = 1;    // environment: starts, prey kinds
inline constexpr uint64_t kStreamAgent = 2;  // agent: initialisation, action choice

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    uint64_t s = seed;
    for (uint64_t& w : s_) w = SplitMix64(s);
  }

  // 64 uniformly random bits (xoshiro256**).
  uint64_t NextU64() {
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

  // Uniform on [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }

  // Uniform integer in [0, n), n >= 1, without modulo bias (Lemire 2019).
  uint32_t UniformInt(uint32_t n) {
    uint64_t m = (NextU64() >> 32) * n;
    auto low = static_cast<uint32_t>(m);
    if (low < n) {
      const uint32_t threshold = static_cast<uint32_t>(-n) % n;
      while (low < threshold) {
        m = (NextU64() >> 32) * n;
        low = static_cast<uint32_t>(m);
      }
    }
    return static_cast<uint32_t>(m >> 32);
  }

  // Standard normal variate: Marsaglia's polar method, which needs only log
  // and sqrt (DetLog, and the correctly rounded std::sqrt), so it gives the
  // same bits on every CPU. One variate per call (the second of the pair is
  // dropped) so that the engine state alone determines the sequence.
  double Normal() {
    for (;;) {
      const double u = 2.0 * Uniform() - 1.0;
      const double v = 2.0 * Uniform() - 1.0;
      const double s = u * u + v * v;
      if (s > 0 && s < 1) return u * std::sqrt(-2.0 * DetLog(s) / s);
    }
  }

 private:
  static constexpr uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace mmrl
