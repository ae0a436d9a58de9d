// A shorter-latency exp for the modular hunting agents (modified CQ-L,
// discrete MMRL): the same reduction and the same Taylor coefficients as
// DetExp (core/util/det_math.h), the polynomial evaluated by Estrin's scheme
// instead of Horner's, and the Gibbs weights of eqs 33 and 51 through it.
//
// Why: CQ-L's and MMRL's steps are chains of dependent exps (the gate or
// prior, then the Gibbs weights of the next action, eqs 49-54 and 21-33), so
// an exp's latency, not its throughput, sets their speed. Horner's 13
// dependent multiply-adds take ~80 cycles; Estrin's tree evaluates the same
// polynomial in 5 levels (~25 cycles).
//
// Change of arithmetic (against DetExp): the sum of the 14 terms is
// associated differently, so the last bit may differ. The bound, both ways:
// e^r = 1 + t with t = r + r^2/2 + ... summed in a tree whose parts are all
// smaller than |t| <= 0.42; t carries at most ~1 ulp of t (2^-54 relative to
// the result), 1 + t rounds once (half an ulp), the truncation of the series
// is below 2e-17 and the product by 2^k is exact: a relative error below
// 2^-52 (2.2e-16, 1 ulp) in every lane (tests/core/hunting_math_test.cc
// measures it against long double expl). Plain IEEE double operations in a
// fixed order, lane by lane (the project compiles with -ffp-contract=off, no
// FMA): the same bits on every x86-64 CPU, in SSE2 or AVX code.
//
// A file of its own: only the hunting agents use it; DetExp, DetExpN and the
// Gibbs helpers of core/util/gibbs.h (flat Q, the oracle, the pendulum
// agents) are unchanged.
#pragma once

#include <cstdint>
#include <cstring>

#include "core/util/det_math.h"
#include "core/util/gibbs.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

namespace internal {

using mmrl::internal::kFastExpLimit;  // |x| <= 706: k stays in [-1019, 1019]

// e^x in every lane, for |x| <= kFastExpLimit. x = k ln2 + r as in DetExp
// (k = round(x / ln2) by the magic number, ln2 in two parts), then
// e^r = 1 + t, t = sum_{j=1..13} r^j / j! by Estrin's scheme, then 2^k from
// its bits (exact). Locals only (never passed by value): no ABI question.
template <class V, class U>
inline void EstrinExpLanes(const V& x, V* out) {
  constexpr V kInvLn2 = V{} + 1.4426950408889634;
  constexpr V kLn2Hi = V{} + 6.93147180369123816490e-01;
  constexpr V kLn2Lo = V{} + 1.90821492927058770002e-10;
  constexpr V kMagic = V{} + 6755399441055744.0;  // 1.5 * 2^52
  constexpr V kBias = V{} + 1023.0;
  constexpr V kTwo52 = V{} + 4503599627370496.0;
  constexpr V kOne = V{} + 1.0;
  // 1 / j! for j = 2 .. 13 (DetExp's coefficients).
  constexpr V c2 = V{} + 0.5, c3 = V{} + 1.0 / 6.0, c4 = V{} + 1.0 / 24.0, c5 = V{} + 1.0 / 120.0,
              c6 = V{} + 1.0 / 720.0, c7 = V{} + 1.0 / 5040.0, c8 = V{} + 1.0 / 40320.0,
              c9 = V{} + 1.0 / 362880.0, c10 = V{} + 1.0 / 3628800.0, c11 = V{} + 1.0 / 39916800.0,
              c12 = V{} + 1.0 / 479001600.0, c13 = V{} + 1.0 / 6227020800.0;
  const V y = x * kInvLn2;
  const V k = (y + kMagic) - kMagic;
  const V r = (x - k * kLn2Hi) - k * kLn2Lo;
  const V r2 = r * r;
  const V r4 = r2 * r2;
  const V r8 = r4 * r4;
  // t = (r + r^2 (c2 + c3 r)) + r^4 ((c4 + c5 r) + r^2 (c6 + c7 r))
  //     + r^8 (((c8 + c9 r) + r^2 (c10 + c11 r)) + r^4 (c12 + c13 r))
  const V a = r + r2 * (c2 + c3 * r);
  const V b = (c4 + c5 * r) + r2 * (c6 + c7 * r);
  const V c = ((c8 + c9 * r) + r2 * (c10 + c11 * r)) + r4 * (c12 + c13 * r);
  const V t = (a + r4 * b) + r8 * c;
  const V p = kOne + t;
  const V biased = (k + kBias) + kTwo52;
  U bits;
  std::memcpy(&bits, &biased, sizeof bits);
  bits <<= 52;
  V two_k;
  std::memcpy(&two_k, &bits, sizeof two_k);
  *out = p * two_k;
}

inline bool InFastRange(double x) { return x >= -kFastExpLimit && x <= kFastExpLimit; }

}  // namespace internal

// out[i] ~ e^x[i] for i < n (`out` may be `x`), within 1 ulp (see the top):
// four lanes at a time (the rest two, then one) through EstrinExpLanes; a
// group with an argument outside +-706 (or a NaN) goes through DetExp lane by
// lane (also within 1 ulp; it handles overflow, underflow and subnormals).
inline void EstrinExpN(const double* x, double* out, int n) {
  using internal::InFastRange;
  using mmrl::internal::V2d;
  using mmrl::internal::V2u;
  using mmrl::internal::V4d;
  using mmrl::internal::V4u;
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    if (InFastRange(x[i]) & InFastRange(x[i + 1]) & InFastRange(x[i + 2]) & InFastRange(x[i + 3]))
        [[likely]] {
      const V4d a = {x[i], x[i + 1], x[i + 2], x[i + 3]};
      V4d e;
      internal::EstrinExpLanes<V4d, V4u>(a, &e);
      for (int j = 0; j < 4; ++j) out[i + j] = e[j];
    } else {
      for (int j = 0; j < 4; ++j) out[i + j] = DetExp(x[i + j]);
    }
  }
  for (; i < n; i += 2) {
    const bool two = i + 1 < n;
    const double x1 = two ? x[i + 1] : 0.0;
    if (InFastRange(x[i]) & InFastRange(x1)) [[likely]] {
      const V2d a = {x[i], x1};
      V2d e;
      internal::EstrinExpLanes<V2d, V2u>(a, &e);
      out[i] = e[0];
      if (two) out[i + 1] = e[1];
    } else {
      out[i] = DetExp(x[i]);
      if (two) out[i + 1] = DetExp(x1);
    }
  }
}

// GibbsWeights (core/util/gibbs.h) through EstrinExpN: w[k] ~
// exp(beta (q[k] - max_v q[v])) within 1 ulp, and their sum in k order
// (eqs 33, 51). Sample with SampleGibbsWeights.
inline double EstrinGibbsWeights(const double* q, int n, double beta, double* w) {
  MMRL_CHECK(n >= 1 && n <= kMaxGibbsActions, "n = " + std::to_string(n));
  double qmax = q[0];
  for (int k = 1; k < n; ++k) qmax = q[k] > qmax ? q[k] : qmax;
  for (int k = 0; k < n; ++k) w[k] = beta * (q[k] - qmax);
  EstrinExpN(w, w, n);
  double sum = 0;
  for (int k = 0; k < n; ++k) sum += w[k];
  return sum;
}

// SampleGibbs (core/util/gibbs.h) with EstrinGibbsWeights: one uniform variate.
inline int EstrinSampleGibbs(const double* q, int n, double beta, Rng& rng) {
  double w[kMaxGibbsActions];
  const double sum = EstrinGibbsWeights(q, n, beta, w);
  return SampleGibbsWeights(w, n, sum, rng);
}

}  // namespace mmrl::hunting
