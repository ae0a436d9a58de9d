// Simulation helpers for the calibration tests of stats/: streams drawn with
// the project's own engine (core/util/rng.h), so every test sees the same
// numbers on every machine. Tolerances and sizes in one place.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "core/util/rng.h"

namespace mmrl::stats::testing {

// The calibration setting of issue 12: >= 2000 simulated streams per method
// and case, each checked after every observation up to kStreamLength.
inline constexpr int kStreams = 2000;
inline constexpr int kStreamLength = 200;
inline constexpr double kAlpha = 0.05;
// A stream generator per (test, case, stream): independent, reproducible.
inline Rng StreamRng(uint64_t test, uint64_t case_index, uint64_t stream) {
  return Rng(DeriveSeed(DeriveSeed(test, case_index), stream));
}

// Beta(a, b) in [0, 1], for the shapes the tests use, by exact transforms
// that cost a few uniforms (cheap under the sanitizers): integer a, b >= 1 as
// the a-th smallest of a + b - 1 uniforms (a + b <= 17), and Beta(1/2, 1/2)
// (the arcsine law) as sin^2(pi u / 2). Aborts on any other shape.
inline double Beta(Rng& rng, double a, double b) {
  if (a == 0.5 && b == 0.5) {
    const double s = std::sin(1.5707963267948966 * rng.Uniform());
    return s * s;
  }
  const int ia = static_cast<int>(a), ib = static_cast<int>(b);
  if (ia != a || ib != b || ia < 1 || ib < 1 || ia + ib > 17) std::abort();
  double u[16];
  const int k = ia + ib - 1;
  for (int i = 0; i < k; ++i) u[i] = rng.Uniform();
  std::nth_element(u, u + (ia - 1), u + k);
  return u[ia - 1];
}

inline bool Bernoulli(Rng& rng, double p) { return rng.Uniform() < p; }

}  // namespace mmrl::stats::testing
