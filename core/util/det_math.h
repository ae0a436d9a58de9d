// exp, log, sin and cos that give the same bits on every x86-64 CPU.
//
// glibc picks its exp/log/cos implementation at load time from the CPU's
// features (an FMA variant on newer CPUs), and the variants may round the
// last bit differently. A learning run is chaotic: one different bit in a
// responsibility changes every later trial. So that a run is a pure function
// of (configuration, seed) on any worker, core draws its transcendental
// functions from here: plain IEEE double arithmetic in a fixed order (the
// project compiles with -ffp-contract=off, so no FMA is ever contracted),
// accurate to about 1 ulp. std::sqrt is exact (correctly rounded) and safe.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace mmrl {

namespace internal {

// std::nearbyint(y) in the default rounding mode (round half to even), without
// the library call: adding and subtracting 1.5 * 2^52 rounds y to an integer
// exactly as nearbyint does for |y| < 2^51 (the project never changes the
// rounding mode, and -ffp-contract=off keeps the two operations apart).
inline double RoundHalfEven(double y) {
  constexpr double kMagic = 6755399441055744.0;                        // 1.5 * 2^52
  if (!(std::fabs(y) < 2251799813685248.0)) return std::nearbyint(y);  // 2^51; NaN too
  return (y + kMagic) - kMagic;
}

// std::ldexp(p, k) for p in [0.5, 2): a product by 2^k built from its bits
// when the result stays normal (so the product is exact and equal to ldexp's),
// std::ldexp otherwise (subnormal or overflowing results).
inline double ScaleByPow2(double p, int k) {
  if (k < -1020 || k > 1022) return std::ldexp(p, k);
  const uint64_t bits = static_cast<uint64_t>(k + 1023) << 52;
  double two_k;
  std::memcpy(&two_k, &bits, sizeof two_k);
  return p * two_k;
}

// std::frexp(x, e) for finite x > 0, read from the bits when x is normal (the
// same m and e as frexp: both are exact), std::frexp for subnormal x. Inline,
// so that DetLog makes no library call.
inline double Frexp(double x, int* e) {
  uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  const int biased = static_cast<int>(bits >> 52) & 0x7ff;
  if (biased == 0 || biased == 0x7ff) return std::frexp(x, e);  // subnormal, 0, inf, NaN
  *e = biased - 1022;
  bits = (bits & 0x800fffffffffffffULL) | (uint64_t{1022} << 52);
  double m;
  std::memcpy(&m, &bits, sizeof m);
  return m;
}

}  // namespace internal

// e^x. Overflows to +inf above 709.78, underflows to 0 below -745.13.
inline double DetExp(double x) {
  if (!(x == x)) return x;  // NaN
  if (x > 709.782712893384) return std::numeric_limits<double>::infinity();
  if (x < -745.1332191019412) return 0.0;
  // x = k ln2 + r, |r| <= ln2/2, with ln2 split so that k*kLn2Hi is exact.
  constexpr double kInvLn2 = 1.4426950408889634;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double k = internal::RoundHalfEven(x * kInvLn2);
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;
  // Taylor series of e^r to r^13 / 13!: truncation < 2e-17 for |r| <= 0.347.
  double p = 1.0 / 6227020800.0;
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  return internal::ScaleByPow2(p, static_cast<int>(k));  // exact scaling by 2^k
}

namespace internal {

// Doubles in the lanes of a register (GCC vector extensions): +, -, * act
// lane by lane with the IEEE rounding of the scalar operations. Four lanes
// are one AVX register in code compiled for AVX, two SSE2 registers otherwise.
using V2d = double __attribute__((vector_size(16)));
using V2u = uint64_t __attribute__((vector_size(16)));
using V4d = double __attribute__((vector_size(32)));
using V4u = uint64_t __attribute__((vector_size(32)));

inline constexpr double kFastExpLimit = 706.0;  // |x| <= this: no special case in DetExp

// DetExp of every lane, for |x| <= kFastExpLimit: DetExp's operations in
// DetExp's order (k = round(x / ln2) stays in [-1019, 1019], so DetExp takes
// its magic-number rounding and its exact 2^k product), hence DetExp's bits.
// Used with locals only (never passed by value): no ABI question for V4d.
template <class V, class U>
inline void DetExpLanes(const V& x, V* out) {
  // Each constant as a vector, so that an operation reads it from memory
  // (SSE2 has no broadcast of a scalar operand).
  constexpr V kInvLn2 = V{} + 1.4426950408889634;
  constexpr V kLn2Hi = V{} + 6.93147180369123816490e-01;
  constexpr V kLn2Lo = V{} + 1.90821492927058770002e-10;
  constexpr V kMagic = V{} + 6755399441055744.0;  // 1.5 * 2^52, as in RoundHalfEven
  constexpr V kBias = V{} + 1023.0;
  constexpr V kTwo52 = V{} + 4503599627370496.0;
  // 1 / n! for n = 13, 12, ..., 2, and the two 1s, as in DetExp.
  constexpr double kC[14] = {1.0 / 6227020800.0,
                             1.0 / 479001600.0,
                             1.0 / 39916800.0,
                             1.0 / 3628800.0,
                             1.0 / 362880.0,
                             1.0 / 40320.0,
                             1.0 / 5040.0,
                             1.0 / 720.0,
                             1.0 / 120.0,
                             1.0 / 24.0,
                             1.0 / 6.0,
                             0.5,
                             1.0,
                             1.0};
  const V y = x * kInvLn2;
  const V k = (y + kMagic) - kMagic;
  const V r = (x - k * kLn2Hi) - k * kLn2Lo;
  V p = V{} + kC[0];
  for (int i = 1; i < 14; ++i) p = p * r + (V{} + kC[i]);
  // 2^k from its bits, as ScaleByPow2: k + 1023 (an integer in [4, 2042]) plus
  // 2^52 holds k + 1023 in its low mantissa bits; shifted up, they are the exponent.
  const V biased = (k + kBias) + kTwo52;
  U bits;
  std::memcpy(&bits, &biased, sizeof bits);
  bits <<= 52;
  V two_k;
  std::memcpy(&two_k, &bits, sizeof two_k);
  *out = p * two_k;
}

inline bool FastExpArg(double x) { return x >= -kFastExpLimit && x <= kFastExpLimit; }

}  // namespace internal

// out[i] = DetExp(x[i]) for i < n, bit for bit (`out` may be `x`). When every
// argument is within +-kFastExpLimit (the usual case: shifted log-weights and
// Gibbs arguments are <= 0 and moderate), they are taken four at a time (the
// rest two at a time) through DetExpLanes, which evaluates DetExp's
// operations in every lane of a register at once: about half the instructions
// of n calls, and no branch inside. Otherwise (or if one is NaN) each goes
// through DetExp itself. (Lanes are filled from scalars, not loaded as one
// vector: the arguments have usually just been stored one by one, and a wide
// load of narrow stores stalls.)
inline void DetExpN(const double* x, double* out, int n) {
  bool fast = true;
  for (int i = 0; i < n; ++i) fast &= internal::FastExpArg(x[i]);
  if (!fast) [[unlikely]] {
    for (int i = 0; i < n; ++i) out[i] = DetExp(x[i]);
    return;
  }
  using internal::V2d;
  using internal::V2u;
  using internal::V4d;
  using internal::V4u;
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    const V4d a = {x[i], x[i + 1], x[i + 2], x[i + 3]};
    V4d e;
    internal::DetExpLanes<V4d, V4u>(a, &e);
    for (int j = 0; j < 4; ++j) out[i + j] = e[j];
  }
  if (i + 2 <= n) {
    const V2d a = {x[i], x[i + 1]};
    V2d e;
    internal::DetExpLanes<V2d, V2u>(a, &e);
    out[i] = e[0];
    out[i + 1] = e[1];
    i += 2;
  }
  if (i < n) {
    const V2d a = {x[i], 0.0};
    V2d e;
    internal::DetExpLanes<V2d, V2u>(a, &e);
    out[i] = e[0];
  }
}

// Natural logarithm. log(0) = -inf, log(x < 0) = NaN, log(inf) = inf.
inline double DetLog(double x) {
  if (!(x == x) || x == std::numeric_limits<double>::infinity()) return x;
  if (x < 0) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return -std::numeric_limits<double>::infinity();
  int e = 0;
  double m = internal::Frexp(x, &e);  // x = m 2^e, m in [0.5, 1); exact
  if (m < 0.70710678118654752440) {
    m *= 2;  // exact
    --e;
  }
  // log m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716.
  const double s = (m - 1.0) / (m + 1.0);
  const double s2 = s * s;
  double p = 1.0 / 21;
  p = p * s2 + 1.0 / 19;
  p = p * s2 + 1.0 / 17;
  p = p * s2 + 1.0 / 15;
  p = p * s2 + 1.0 / 13;
  p = p * s2 + 1.0 / 11;
  p = p * s2 + 1.0 / 9;
  p = p * s2 + 1.0 / 7;
  p = p * s2 + 1.0 / 5;
  p = p * s2 + 1.0 / 3;
  const double log_m = 2 * s + 2 * s * s2 * p;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * kLn2Hi + (log_m + de * kLn2Lo);
}

namespace internal {

using V2b = int64_t __attribute__((vector_size(16)));  // a lane comparison: -1 or 0

// DetLog of both lanes, for normal (positive, finite, not subnormal) x:
// DetLog's operations in DetLog's order, lane by lane, hence DetLog's bits.
// Frexp reads the exponent and mantissa from the bits, as internal::Frexp
// does for a normal x; the branch on m becomes a lane select.
inline V2d DetLogLanes(V2d x) {
  static constexpr V2u kMantissa = {0x000fffffffffffffULL, 0x000fffffffffffffULL};
  static constexpr V2u kHalfExp = {uint64_t{1022} << 52, uint64_t{1022} << 52};
  static constexpr V2u kTwo52Bits = {0x4330000000000000ULL, 0x4330000000000000ULL};
  static constexpr V2d kTwo52 = {4503599627370496.0, 4503599627370496.0};
  static constexpr V2d kBias = {1022.0, 1022.0};
  static constexpr V2d kSqrtHalf = {0.70710678118654752440, 0.70710678118654752440};
  static constexpr V2d kOne = {1.0, 1.0}, kTwo = {2.0, 2.0};
  static constexpr V2d kLn2Hi = {6.93147180369123816490e-01, 6.93147180369123816490e-01};
  static constexpr V2d kLn2Lo = {1.90821492927058770002e-10, 1.90821492927058770002e-10};
  // 1 / (2k + 1) for k = 10, 9, ..., 1, as in DetLog.
  static constexpr V2d kC[10] = {{1.0 / 21, 1.0 / 21}, {1.0 / 19, 1.0 / 19}, {1.0 / 17, 1.0 / 17},
                                 {1.0 / 15, 1.0 / 15}, {1.0 / 13, 1.0 / 13}, {1.0 / 11, 1.0 / 11},
                                 {1.0 / 9, 1.0 / 9},   {1.0 / 7, 1.0 / 7},   {1.0 / 5, 1.0 / 5},
                                 {1.0 / 3, 1.0 / 3}};
  V2u bits;
  std::memcpy(&bits, &x, sizeof bits);
  // x = m 2^e, m in [0.5, 1): e = biased exponent - 1022, as a double (exact).
  const V2u ebits = (bits >> 52) | kTwo52Bits;
  V2d e;
  std::memcpy(&e, &ebits, sizeof e);
  e = (e - kTwo52) - kBias;
  const V2u mbits = (bits & kMantissa) | kHalfExp;
  V2d m;
  std::memcpy(&m, &mbits, sizeof m);
  const V2b small = m < kSqrtHalf;
  m = small ? m * kTwo : m;  // exact
  e = small ? e - kOne : e;  // exact
  const V2d s = (m - kOne) / (m + kOne);
  const V2d s2 = s * s;
  V2d p = kC[0];
  for (int i = 1; i < 10; ++i) p = p * s2 + kC[i];
  const V2d log_m = kTwo * s + kTwo * s * s2 * p;
  return e * kLn2Hi + (log_m + e * kLn2Lo);
}

inline bool FastLogArg(double x) {
  return x >= std::numeric_limits<double>::min() && x <= std::numeric_limits<double>::max();
}

}  // namespace internal

// out[i] = DetLog(x[i]) for i < n, bit for bit (`out` may be `x`): two at a
// time through DetLogLanes when every x[i] is normal (positive, finite, not
// subnormal), else each through DetLog.
inline void DetLogN(const double* x, double* out, int n) {
  bool fast = true;
  for (int i = 0; i < n; ++i) fast &= internal::FastLogArg(x[i]);
  if (!fast) [[unlikely]] {
    for (int i = 0; i < n; ++i) out[i] = DetLog(x[i]);
    return;
  }
  int i = 0;
  for (; i + 2 <= n; i += 2) {
    const internal::V2d l = internal::DetLogLanes(internal::V2d{x[i], x[i + 1]});
    out[i] = l[0];
    out[i + 1] = l[1];
  }
  if (i < n) out[i] = internal::DetLogLanes(internal::V2d{x[i], 1.0})[0];
}

namespace internal {

// sin r and cos r for |r| <= pi/4 (plus a little): Taylor series to r^21 and
// r^20, truncation below 1e-20.
inline double SinKernel(double r) {
  const double r2 = r * r;
  double p = -1.0 / 51090942171709440000.0;
  p = p * r2 + 1.0 / 121645100408832000.0;
  p = p * r2 - 1.0 / 355687428096000.0;
  p = p * r2 + 1.0 / 1307674368000.0;
  p = p * r2 - 1.0 / 6227020800.0;
  p = p * r2 + 1.0 / 39916800.0;
  p = p * r2 - 1.0 / 362880.0;
  p = p * r2 + 1.0 / 5040.0;
  p = p * r2 - 1.0 / 120.0;
  p = p * r2 + 1.0 / 6.0;
  return r - r * r2 * p;
}
inline double CosKernel(double r) {
  const double r2 = r * r;
  double p = 1.0 / 2432902008176640000.0;
  p = p * r2 - 1.0 / 6402373705728000.0;
  p = p * r2 + 1.0 / 20922789888000.0;
  p = p * r2 - 1.0 / 87178291200.0;
  p = p * r2 + 1.0 / 479001600.0;
  p = p * r2 - 1.0 / 3628800.0;
  p = p * r2 + 1.0 / 40320.0;
  p = p * r2 - 1.0 / 720.0;
  p = p * r2 + 1.0 / 24.0;
  // 1 - r2/2 + r2^2 p, ordered so that the leading 1 is added last.
  const double h = 0.5 * r2;
  return 1.0 - (h - r2 * r2 * p);
}

// x = k pi/2 + r with |r| <= pi/4 (Cody-Waite, pi/2 in three parts; the
// first has 33 significant bits, so k * kPio2_1 is exact for |k| < 2^20).
// Returns k mod 4. Accurate for |x| < 1e5, which is all a pendulum needs.
inline int ReduceHalfPi(double x, double* r) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_3 = 2.02226624871116645580e-21;
  const double k = RoundHalfEven(x * kTwoOverPi);
  *r = ((x - k * kPio2_1) - k * kPio2_2) - k * kPio2_3;
  if (std::fabs(k) < 1e9) return static_cast<int>(static_cast<int64_t>(k) & 3);  // k mod 4
  double q = std::fmod(k, 4.0);  // exact; no integer conversion of a huge k
  if (q < 0) q += 4;
  return static_cast<int>(q);
}

// sin x and cos x from a kernel pair on |r| <= pi/4 after ReduceHalfPi: the
// quadrant's sign and swap (DetSinCos, and core/util/fast_math.h's FastSinCos
// with its Estrin kernels). NaN and inf give NaN. SinWith and CosWith
// evaluate only the kernel they need: SinCosWith's bits.
template <double (*Sin)(double), double (*Cos)(double)>
inline void SinCosWith(double x, double* s, double* c) {
  if (!std::isfinite(x)) {
    *s = *c = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  double r = 0;
  const int q = ReduceHalfPi(x, &r);
  const double sr = Sin(r);
  const double cr = Cos(r);
  switch (q) {
    case 0:
      *s = sr;
      *c = cr;
      break;
    case 1:
      *s = cr;
      *c = -sr;
      break;
    case 2:
      *s = -sr;
      *c = -cr;
      break;
    default:
      *s = -cr;
      *c = sr;
      break;
  }
}
template <double (*Sin)(double), double (*Cos)(double)>
inline double SinWith(double x) {
  if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  double r = 0;
  switch (ReduceHalfPi(x, &r)) {
    case 0:
      return Sin(r);
    case 1:
      return Cos(r);
    case 2:
      return -Sin(r);
    default:
      return -Cos(r);
  }
}
template <double (*Sin)(double), double (*Cos)(double)>
inline double CosWith(double x) {
  if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  double r = 0;
  switch (ReduceHalfPi(x, &r)) {
    case 0:
      return Cos(r);
    case 1:
      return -Sin(r);
    case 2:
      return -Cos(r);
    default:
      return Sin(r);
  }
}

}  // namespace internal

// sin x and cos x, within 2 ulp of glibc for |x| < 1e5 (tests/core/det_math_test.cc).
// Larger |x| loses accuracy (no Payne-Hanek reduction); NaN and inf give NaN.
inline void DetSinCos(double x, double* s, double* c) {
  internal::SinCosWith<internal::SinKernel, internal::CosKernel>(x, s, c);
}
// DetSin and DetCos evaluate only the kernel they need: the same bits as DetSinCos.
inline double DetSin(double x) {
  return internal::SinWith<internal::SinKernel, internal::CosKernel>(x);
}
inline double DetCos(double x) {
  return internal::CosWith<internal::SinKernel, internal::CosKernel>(x);
}

// arctan x, within 2 ulp of glibc (tests/core/det_math_test.cc). Reduction:
// |x| > 1 -> pi/2 - atan(1/|x|); |x| > tan(pi/8) -> pi/4 + atan((x-1)/(x+1));
// then the odd Taylor series on |t| <= 0.4143 to t^49.
inline double DetAtan(double x) {
  if (!(x == x)) return x;
  constexpr double kPio2Hi = 1.57079632679489655800e+00;
  constexpr double kPio2Lo = 6.12323399573676603587e-17;
  constexpr double kPio4Hi = 7.85398163397448278999e-01;
  constexpr double kPio4Lo = 3.06161699786838301793e-17;
  const bool neg = x < 0;
  double a = neg ? -x : x;
  const bool inv = a > 1;
  if (inv) a = 1 / a;
  const bool shift = a > 0.41421356237309503;
  const double t = shift ? (a - 1) / (a + 1) : a;
  const double t2 = t * t;
  // p(s) = sum_k s^k / (2k + 3), s = -t^2, to k = 23 (|s| <= 0.1716: the
  // rest is below 1e-19 of p), as four interleaved Horner chains in s^4
  // (the chains are independent, so the latency is about a quarter of one).
  const double s1 = -t2, s2 = s1 * s1, s4 = s2 * s2;
  static constexpr auto kInv = [] {  // 1 / (2k + 3), correctly rounded
    std::array<double, 24> table{};
    for (int k = 0; k < 24; ++k) table[k] = 1.0 / (2 * k + 3);
    return table;
  }();
  double h[4];
  for (int j = 0; j < 4; ++j) {
    double c = kInv[j + 20];
    for (int k = j + 16; k >= 0; k -= 4) c = c * s4 + kInv[k];
    h[j] = c;
  }
  const double p = (h[0] + s1 * h[1]) + s2 * (h[2] + s1 * h[3]);
  double r = t - t * t2 * p;  // t - t^3/3 + t^5/5 - ...
  if (shift) r = kPio4Hi + (r + kPio4Lo);
  if (inv) r = kPio2Hi - (r - kPio2Lo);
  return neg ? -r : r;
}

}  // namespace mmrl
