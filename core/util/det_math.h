// exp and log that give the same bits on every x86-64 CPU.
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

#include <cmath>
#include <limits>

namespace mmrl {

// e^x. Overflows to +inf above 709.78, underflows to 0 below -745.13.
inline double DetExp(double x) {
  if (!(x == x)) return x;  // NaN
  if (x > 709.782712893384) return std::numeric_limits<double>::infinity();
  if (x < -745.1332191019412) return 0.0;
  // x = k ln2 + r, |r| <= ln2/2, with ln2 split so that k*kLn2Hi is exact.
  constexpr double kInvLn2 = 1.4426950408889634;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double k = std::nearbyint(x * kInvLn2);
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
  return std::ldexp(p, static_cast<int>(k));  // exact scaling by 2^k
}

// Natural logarithm. log(0) = -inf, log(x < 0) = NaN, log(inf) = inf.
inline double DetLog(double x) {
  if (!(x == x) || x == std::numeric_limits<double>::infinity()) return x;
  if (x < 0) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return -std::numeric_limits<double>::infinity();
  int e = 0;
  double m = std::frexp(x, &e);  // x = m 2^e, m in [0.5, 1); exact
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

}  // namespace mmrl
