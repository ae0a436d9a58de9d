// exp, sin and cos with the range reductions and polynomials of det_math.h,
// evaluated with a shorter dependency chain: each polynomial by Estrin's
// scheme (pairs of terms combined by r^2, r^4, r^8) instead of Horner's rule.
// The operations are plain IEEE double arithmetic in a fixed order (the
// project compiles with -ffp-contract=off), so the results are the same bits
// on every x86-64 CPU, as det_math.h's are; they are NOT det_math.h's bits:
// Estrin's scheme rounds its partial sums differently. Measured against
// DetExp / DetSin / DetCos over 10^6 random arguments each
// (tests/core/fast_math_test.cc): exp at most 2 ulp apart (|x| <= 706), sin
// and cos at most 1 ulp (|x| <= 100): relative error < 5e-16 beyond
// det_math.h's own (about 1 ulp). A Horner chain of 13 (exp) or 10 (sin) dependent
// multiply-adds becomes about 4 levels, which is what a step that waits on
// each result pays (the pendulum's RK4 stages, eq 21's responsibilities).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "core/util/det_math.h"

namespace mmrl {

namespace internal {

// sum_{k=0}^{13} r^k / k! by Estrin's scheme (DetExp's Taylor polynomial).
// V is double or a GCC vector of doubles (scalars broadcast in V's operations).
template <class V>
inline void ExpPolyEstrin(const V& r, V* out) {
  constexpr double c2 = 0.5, c3 = 1.0 / 6.0, c4 = 1.0 / 24.0, c5 = 1.0 / 120.0, c6 = 1.0 / 720.0,
                   c7 = 1.0 / 5040.0, c8 = 1.0 / 40320.0, c9 = 1.0 / 362880.0,
                   c10 = 1.0 / 3628800.0, c11 = 1.0 / 39916800.0, c12 = 1.0 / 479001600.0,
                   c13 = 1.0 / 6227020800.0;
  const V r2 = r * r;
  const V r4 = r2 * r2;
  const V r8 = r4 * r4;
  const V p01 = 1.0 + r;
  const V p23 = c2 + c3 * r;
  const V p45 = c4 + c5 * r;
  const V p67 = c6 + c7 * r;
  const V p89 = c8 + c9 * r;
  const V pab = c10 + c11 * r;
  const V pcd = c12 + c13 * r;
  const V q0 = p01 + p23 * r2;
  const V q1 = p45 + p67 * r2;
  const V q2 = p89 + pab * r2;
  const V s0 = q0 + q1 * r4;
  const V s1 = q2 + pcd * r4;
  *out = s0 + s1 * r8;
}

// e^x for |x| <= kFastExpLimit (DetExp's reduction x = k ln2 + r and its
// exact 2^k from the bits; the polynomial by Estrin). U: V's integer twin.
// Locals only, by reference (no ABI question for a V4d in code without AVX).
template <class V, class U>
inline void FastExpLanes(const V& x, V* out) {
  constexpr double kInvLn2 = 1.4426950408889634;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52: round half to even
  constexpr double kTwo52 = 4503599627370496.0;
  const V k = (x * kInvLn2 + kMagic) - kMagic;
  const V r = (x - k * kLn2Hi) - k * kLn2Lo;
  V p;
  ExpPolyEstrin(r, &p);
  // 2^k: k + 1023 (an integer in [4, 2042]) in the low mantissa bits of
  // (k + 1023) + 2^52, shifted up into the exponent field.
  const V biased = (k + 1023.0) + kTwo52;
  U bits;
  std::memcpy(&bits, &biased, sizeof bits);
  bits <<= 52;
  V two_k;
  std::memcpy(&two_k, &bits, sizeof two_k);
  *out = p * two_k;
}

// DetSin's kernel to r^17 (DetSin's series goes to r^21; for |r| <= pi/4 the
// terms from r^19 on are below 2e-19 of sin r): r - r^3 p(r^2), p by Estrin
// (8 coefficients).
inline double SinKernelEstrin(double r) {
  const double z = r * r, z2 = z * z, z4 = z2 * z2;
  const double p01 = 1.0 / 6.0 - z * (1.0 / 120.0);
  const double p23 = 1.0 / 5040.0 - z * (1.0 / 362880.0);
  const double p45 = 1.0 / 39916800.0 - z * (1.0 / 6227020800.0);
  const double p67 = 1.0 / 1307674368000.0 - z * (1.0 / 355687428096000.0);
  const double p = (p01 + p23 * z2) + (p45 + p67 * z2) * z4;
  return r - r * z * p;
}
// DetCos's kernel to r^16 (DetCos's goes to r^20; the terms from r^18 on are
// below 3e-18 for |r| <= pi/4): 1 - (z/2 - z^2 p(z)), z = r^2, p by Estrin
// (7 coefficients).
inline double CosKernelEstrin(double r) {
  const double z = r * r, z2 = z * z, z4 = z2 * z2;
  const double p01 = 1.0 / 24.0 - z * (1.0 / 720.0);
  const double p23 = 1.0 / 40320.0 - z * (1.0 / 3628800.0);
  const double p45 = 1.0 / 479001600.0 - z * (1.0 / 87178291200.0);
  const double p = (p01 + p23 * z2) + (p45 + z2 * (1.0 / 20922789888000.0)) * z4;
  return 1.0 - (0.5 * z - z2 * p);
}

}  // namespace internal

// e^x, within 2 ulp of DetExp; DetExp itself outside |x| <= 706 (and for NaN).
inline double FastExp(double x) {
  if (!(x >= -internal::kFastExpLimit && x <= internal::kFastExpLimit)) [[unlikely]] {
    return DetExp(x);
  }
  double e;
  internal::FastExpLanes<double, uint64_t>(x, &e);
  return e;
}

// e^x of four arguments at once (one evaluation in the lanes of a vector):
// out[j] = FastExp(x[j]) bit for bit.
inline void FastExp4(const double x[4], double out[4]) {
  bool fast = true;
  for (int j = 0; j < 4; ++j) fast &= internal::FastExpArg(x[j]);
  if (!fast) [[unlikely]] {
    for (int j = 0; j < 4; ++j) out[j] = FastExp(x[j]);
    return;
  }
  const internal::V4d a = {x[0], x[1], x[2], x[3]};
  internal::V4d e;
  internal::FastExpLanes<internal::V4d, internal::V4u>(a, &e);
  for (int j = 0; j < 4; ++j) out[j] = e[j];
}

// out[i] = FastExp(x[i]) for i < n, bit for bit (`out` may be `x`): four at a time.
inline void FastExpN(const double* x, double* out, int n) {
  int i = 0;
  for (; i + 4 <= n; i += 4) FastExp4(x + i, out + i);
  for (; i < n; ++i) out[i] = FastExp(x[i]);
}

// sin x and cos x, within 1 ulp of DetSinCos (DetSinCos's reduction and
// quadrants, det_math.h SinCosWith; the kernels by Estrin). Accurate for
// |x| < 1e5, as DetSinCos. FastSin and FastCos evaluate only the kernel they
// need: FastSinCos's bits.
// Two ranges where ReduceHalfPi's k is known without computing it, for the
// same bits with a shorter chain (an RK4 stage waits on each sine):
//  |x| < kNoReductionLimit (< pi/4 with room): k = +0, so r = x exactly and
//    quadrant 0: the kernels take x directly (the pendulum near the bottom).
//  kTopLow < |x| < kTopHigh: x 2/pi rounds to k = +-2 (quadrant 2), so r is
//    ReduceHalfPi's ((x - k c1) - k c2) - k c3 with k = +-2 exactly, without
//    the rounding of x 2/pi before it (the pendulum near the top).
inline constexpr double kNoReductionLimit = 0.78;
inline constexpr double kTopLow = 2.36, kTopHigh = 3.9;
namespace internal {
inline double TopRemainder(double x) {
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // ReduceHalfPi's
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_3 = 2.02226624871116645580e-21;
  const double k = x < 0 ? -2.0 : 2.0;
  return ((x - k * kPio2_1) - k * kPio2_2) - k * kPio2_3;
}
inline bool InTop(double ax) { return ax > kTopLow && ax < kTopHigh; }
}  // namespace internal
inline void FastSinCos(double x, double* s, double* c) {
  const double ax = std::fabs(x);
  if (ax < kNoReductionLimit) {
    *s = internal::SinKernelEstrin(x);
    *c = internal::CosKernelEstrin(x);
    return;
  }
  if (internal::InTop(ax)) {
    const double r = internal::TopRemainder(x);
    *s = -internal::SinKernelEstrin(r);
    *c = -internal::CosKernelEstrin(r);
    return;
  }
  internal::SinCosWith<internal::SinKernelEstrin, internal::CosKernelEstrin>(x, s, c);
}
inline double FastSin(double x) {
  const double ax = std::fabs(x);
  if (ax < kNoReductionLimit) return internal::SinKernelEstrin(x);
  if (internal::InTop(ax)) return -internal::SinKernelEstrin(internal::TopRemainder(x));
  return internal::SinWith<internal::SinKernelEstrin, internal::CosKernelEstrin>(x);
}
inline double FastCos(double x) {
  const double ax = std::fabs(x);
  if (ax < kNoReductionLimit) return internal::CosKernelEstrin(x);
  if (internal::InTop(ax)) return -internal::CosKernelEstrin(internal::TopRemainder(x));
  return internal::CosWith<internal::SinKernelEstrin, internal::CosKernelEstrin>(x);
}

}  // namespace mmrl
