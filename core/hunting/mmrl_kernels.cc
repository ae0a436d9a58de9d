#include "core/hunting/mmrl_kernels.h"

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/hunting/hunting_env.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

void DotRowsSse2(const double* f, const double* v, int n, double* ev) {
  using V2d = double __attribute__((vector_size(16)));
  V2d lo[kNumActions], hi[kNumActions];  // (s0, s1), (s2, s3) per row
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) lo[u] = hi[u] = V2d{0.0, 0.0};  // (no rep stos)
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    V2d v01, v23;
    std::memcpy(&v01, v + j, sizeof v01);
    std::memcpy(&v23, v + j + 2, sizeof v23);
#pragma GCC unroll 8
    for (int u = 0; u < kNumActions; ++u) {
      V2d a, b;
      std::memcpy(&a, f + u * n + j, sizeof a);
      std::memcpy(&b, f + u * n + j + 2, sizeof b);
      lo[u] += a * v01;
      hi[u] += b * v23;
    }
  }
  for (int u = 0; u < kNumActions; ++u) {
    double s0 = lo[u][0];
    for (int k = j; k < n; ++k) s0 += f[u * n + k] * v[k];
    ev[u] = (s0 + lo[u][1]) + (hi[u][0] + hi[u][1]);
  }
}

namespace {

// DotRowsAvx for n = N known at compile time (N = 0: n), so that the hunting
// task's 49 and 50 states get a straight-line tail.
template <int N>
__attribute__((target("avx"), always_inline)) inline void DotRowsAvxN(const double* f,
                                                                      const double* v, int n_,
                                                                      double* ev) {
  const int n = N > 0 ? N : n_;
  using V4d = double __attribute__((vector_size(32)));
  using V2d = double __attribute__((vector_size(16)));
  V4d acc[kNumActions];  // (s0, s1, s2, s3) per row
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) acc[u] = V4d{0.0, 0.0, 0.0, 0.0};  // (no rep stos)
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    V4d vj;
    std::memcpy(&vj, v + j, sizeof vj);
#pragma GCC unroll 8
    for (int u = 0; u < kNumActions; ++u) {
      V4d a;
      std::memcpy(&a, f + u * n + j, sizeof a);
      acc[u] += a * vj;
    }
  }
  // The partial sums taken out of the register half by half, lane by lane
  // (not through memory: a narrow load of a wide store just made stalls).
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) {
    const V2d lo = __builtin_shufflevector(acc[u], acc[u], 0, 1);  // (s0, s1)
    const V2d hi = __builtin_shufflevector(acc[u], acc[u], 2, 3);  // (s2, s3)
    double s0 = lo[0];
    for (int k = j; k < n; ++k) s0 += f[u * n + k] * v[k];
    ev[u] = (s0 + lo[1]) + (hi[0] + hi[1]);
  }
}

}  // namespace

__attribute__((target("avx"))) void DotRowsAvx(const double* f, const double* v, int n,
                                               double* ev) {
  if (n == kCells) return DotRowsAvxN<kCells>(f, v, n, ev);
  if (n == kCells + 1) return DotRowsAvxN<kCells + 1>(f, v, n, ev);
  DotRowsAvxN<0>(f, v, n, ev);
}

void DotModulesSse2(const double* f, const double* v, int n, int m, double* ev) {
  for (int i = 0; i < m; ++i) {
    DotRowsSse2(f + static_cast<size_t>(i) * kNumActions * n, v + static_cast<size_t>(i) * n, n,
                ev + i * kNumActions);
  }
}

namespace {

using V4d = double __attribute__((vector_size(32)));

using V2d = double __attribute__((vector_size(16)));

// ev[k] = (A_k[0] + A_k[1]) + (A_k[2] + A_k[3]) for the four accumulators
// A_0 .. A_3 = a, b, c, d: lanes paired across two rows, so that one add
// makes (s0 + s1) and (s2 + s3) of both, and the two halves then meet in one
// add: DotRowsAvxN's operations, four rows at a time.
__attribute__((target("avx"), always_inline)) inline V4d PairSums(V4d a, V4d b) {
  // (a0 + a1, b0 + b1, a2 + a3, b2 + b3)
  return __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
}
__attribute__((target("avx"), always_inline)) inline void Reduce4Avx(V4d a, V4d b, V4d c, V4d d,
                                                                     double* ev) {
  const V4d ab = PairSums(a, b);
  const V4d cd = PairSums(c, d);
  const V4d sum = __builtin_shufflevector(ab, cd, 0, 1, 4, 5) +  // (s0 + s1) of a, b, c, d
                  __builtin_shufflevector(ab, cd, 2, 3, 6, 7);   // (s2 + s3) of a, b, c, d
  std::memcpy(ev, &sum, sizeof sum);
}
// Reduce4Avx for two accumulators.
__attribute__((target("avx"), always_inline)) inline void Reduce2Avx(V4d a, V4d b, double* ev) {
  const V4d ab = PairSums(a, b);
  const V2d sum = __builtin_shufflevector(ab, ab, 0, 1) + __builtin_shufflevector(ab, ab, 2, 3);
  std::memcpy(ev, &sum, sizeof sum);
}

// DotRowsAvxN of two modules at once (f, v: the first's rows and values, the
// second's follow), for N a multiple of 4 (no tail): ten accumulators, so
// that ten add chains run side by side instead of five (a chain of N / 4
// dependent adds per row is what one module's loop waits on). The same
// operations on the same lanes in the same order: the same bits.
template <int N>
__attribute__((target("avx"), always_inline)) inline void PairAccumulateAvxN(const double* f,
                                                                             const double* v,
                                                                             V4d* a, V4d* b) {
  static_assert(N > 0 && N % 4 == 0);
  const double* f1 = f + kNumActions * N;
  const double* v1 = v + N;
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) a[u] = b[u] = V4d{0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < N; j += 4) {
    V4d v0j, v1j;
    std::memcpy(&v0j, v + j, sizeof v0j);
    std::memcpy(&v1j, v1 + j, sizeof v1j);
#pragma GCC unroll 8
    for (int u = 0; u < kNumActions; ++u) {
      V4d x, y;
      std::memcpy(&x, f + u * N + j, sizeof x);
      std::memcpy(&y, f1 + u * N + j, sizeof y);
      a[u] += x * v0j;
      b[u] += y * v1j;
    }
  }
}

template <int N>
__attribute__((target("avx"), always_inline)) inline void DotModulePairAvxN(const double* f,
                                                                            const double* v,
                                                                            double* ev) {
  V4d a[kNumActions], b[kNumActions];
  PairAccumulateAvxN<N>(f, v, a, b);
  static_assert(kNumActions == 5);  // rows 0-3, 4-7 and 8-9 of the pair
  Reduce4Avx(a[0], a[1], a[2], a[3], ev);
  Reduce4Avx(a[4], b[0], b[1], b[2], ev + 4);
  Reduce2Avx(b[3], b[4], ev + 8);
}

// The q of eq 32 from two modules' accumulators (DotModulePairAvxN's):
// q[u] += lambda_i (r_i(s,u) + gamma (scale_i(s,u) ev_i(s,u))) for module i,
// then i + 1, actions 0-3 in the lanes of q03, action 4 in q4: the operations
// of MmrlAgent::ActionValues, lane by lane.
__attribute__((target("avx"), always_inline)) inline void AddPairToQ(
    const V4d a[kNumActions], const V4d b[kNumActions], const double* scale, const double* r0,
    const double* r1, const double* lambda, double gamma, V4d* q03, double* q4) {
  const V4d ab0 = PairSums(a[0], a[1]), ab1 = PairSums(a[2], a[3]);
  const V4d e0 = __builtin_shufflevector(ab0, ab1, 0, 1, 4, 5) +
                 __builtin_shufflevector(ab0, ab1, 2, 3, 6, 7);  // ev_i, u = 0-3
  const V4d bb0 = PairSums(b[0], b[1]), bb1 = PairSums(b[2], b[3]);
  const V4d e1 = __builtin_shufflevector(bb0, bb1, 0, 1, 4, 5) +
                 __builtin_shufflevector(bb0, bb1, 2, 3, 6, 7);  // ev_i+1, u = 0-3
  const V4d h = PairSums(a[4], b[4]);
  const double e0_4 = h[0] + h[2], e1_4 = h[1] + h[3];  // ev_i and ev_i+1 at u = 4
  V4d s0, s1, ri0, ri1;
  std::memcpy(&s0, scale, sizeof s0);
  std::memcpy(&s1, scale + kNumActions, sizeof s1);
  std::memcpy(&ri0, r0, sizeof ri0);
  std::memcpy(&ri1, r1, sizeof ri1);
  *q03 += lambda[0] * (ri0 + gamma * (s0 * e0));
  *q4 += lambda[0] * (r0[4] + gamma * (scale[4] * e0_4));
  *q03 += lambda[1] * (ri1 + gamma * (s1 * e1));
  *q4 += lambda[1] * (r1[4] + gamma * (scale[kNumActions + 4] * e1_4));
}

template <int N>
__attribute__((target("avx"), always_inline)) inline void DotModulesAvxN(const double* f,
                                                                         const double* v, int n,
                                                                         int m, double* ev) {
  int i = 0;
  if constexpr (N > 0 && N % 4 == 0) {
    for (; i + 2 <= m; i += 2) {
      DotModulePairAvxN<N>(f + static_cast<size_t>(i) * kNumActions * N,
                           v + static_cast<size_t>(i) * N, ev + i * kNumActions);
    }
  }
  for (; i < m; ++i) {
    DotRowsAvxN<N>(f + static_cast<size_t>(i) * kNumActions * n, v + static_cast<size_t>(i) * n, n,
                   ev + i * kNumActions);
  }
}
}  // namespace

__attribute__((target("avx"))) void DotModulesAvx(const double* f, const double* v, int n, int m,
                                                  double* ev) {
  if (n == kCells) return DotModulesAvxN<kCells>(f, v, n, m, ev);
  if (n == kCells + 3)
    return DotModulesAvxN<kCells + 3>(f, v, n, m, ev);  // MmrlAgent's padded rows
  if (n == kCells + 1) return DotModulesAvxN<kCells + 1>(f, v, n, m, ev);
  DotModulesAvxN<0>(f, v, n, m, ev);
}

void FastExp4Sse2(const double* x, double* out) { FastExp4(x, out); }
void DetExp4Sse2(const double* x, double* out) { DetExpN(x, out, 4); }

// flatten: FastExp4's and DetExpN's lanes are inlined here and compiled for
// AVX (a V4d is one register), never called out of line.
__attribute__((target("avx"), flatten)) void FastExp4Avx(const double* x, double* out) {
  FastExp4(x, out);
}
__attribute__((target("avx"), flatten)) void DetExp4Avx(const double* x, double* out) {
  DetExpN(x, out, 4);
}

namespace {

using V4u = uint64_t __attribute__((vector_size(32)));

// Whether every lane of a is in [-kFastExpLimit, kFastExpLimit] (NaN is
// not): FastExp4's test, by one compare of the register.
__attribute__((target("avx"), always_inline)) inline bool AllFastExpArgs(V4d a) {
  const V4d lim = V4d{} + internal::kFastExpLimit;
  const auto in = (a >= -lim) & (a <= lim);  // -1 or 0 per lane
  V4d mask;
  std::memcpy(&mask, &in, sizeof mask);
  return __builtin_ia32_movmskpd256(mask) == 0xf;
}

}  // namespace

namespace {

// ActionValuesAvx's q, actions 0-3 in the lanes of *q03 and action 4 in *q4.
__attribute__((target("avx"), always_inline)) inline void ActionValuesRegs(
    const double* f, const double* v, int m, const double* scale, const double* r, size_t r_stride,
    const double* lambda, double gamma, V4d* q03, double* q4) {
  constexpr int kN = kCells + 3;
  *q03 = V4d{0.0, 0.0, 0.0, 0.0};
  *q4 = 0;
  for (int i = 0; i + 2 <= m; i += 2) {
    V4d a[kNumActions], b[kNumActions];
    PairAccumulateAvxN<kN>(f + static_cast<size_t>(i) * kNumActions * kN,
                           v + static_cast<size_t>(i) * kN, a, b);
    AddPairToQ(a, b, scale + i * kNumActions, r + i * r_stride, r + (i + 1) * r_stride, lambda + i,
               gamma, q03, q4);
  }
}

}  // namespace

__attribute__((target("avx"))) void ActionValuesAvx(const double* f, const double* v, int m,
                                                    const double* scale, const double* r,
                                                    size_t r_stride, const double* lambda,
                                                    double gamma, double* q) {
  V4d q03;
  double q4;
  ActionValuesRegs(f, v, m, scale, r, r_stride, lambda, gamma, &q03, &q4);
  // Lane by lane: the caller reads q one by one (a narrow load of a wide
  // store waits for the store).
  for (int u = 0; u < 4; ++u) q[u] = q03[u];
  q[4] = q4;
}

__attribute__((target("avx"), flatten)) double GibbsWeightsAvx(const double* f, const double* v,
                                                               int m, const double* scale,
                                                               const double* r, size_t r_stride,
                                                               const double* lambda, double gamma,
                                                               double beta, double* w) {
  V4d q03;
  double q4;
  ActionValuesRegs(f, v, m, scale, r, r_stride, lambda, gamma, &q03, &q4);
  static_assert(kNumActions == 5);
  const double q[kNumActions] = {q03[0], q03[1], q03[2], q03[3], q4};
  // GibbsWeightsBy's maximum (the first k holding it) and its arguments.
  double qmax = q[0];
  int64_t imax = 0;
  for (int k = 1; k < kNumActions; ++k) {
    const bool above = q[k] > qmax;
    qmax = above ? q[k] : qmax;
    imax = above ? k : imax;
  }
  if (!(qmax - qmax == 0)) [[unlikely]] {
    return FastGibbsWeights(q, kNumActions, beta, w);  // all n exps
  }
  const V4d a03 = beta * (q03 - qmax);
  const double a4 = beta * (q4 - qmax);
  // The maximum's lane takes the last argument (GibbsWeightsBy: w[imax] =
  // w[n - 1]); its weight is 1 and the last weight is that lane's exp.
  using V4i = int64_t __attribute__((vector_size(32)));
  const V4i is_max = V4i{0, 1, 2, 3} == imax;
  const V4d x = is_max ? V4d{} + a4 : a03;
  V4d e;
  if (AllFastExpArgs(x)) [[likely]] {
    internal::FastExpLanes<V4d, V4u>(x, &e);
  } else {
    const double xs[4] = {x[0], x[1], x[2], x[3]};
    double es[4];
    FastExp4(xs, es);
    e = V4d{es[0], es[1], es[2], es[3]};
  }
  const V4d w03 = is_max ? V4d{} + 1.0 : e;
  const V4d only = is_max ? e : V4d{};  // e[imax] in one lane, +0 in the others
  const double w4 = imax == 4 ? 1.0 : (only[0] + only[1]) + (only[2] + only[3]);  // exact
  double sum = 0;
  for (int k = 0; k < 4; ++k) {
    w[k] = w03[k];
    sum += w03[k];
  }
  w[4] = w4;
  return sum + w4;
}

bool CpuHasAvx() {
  // GCC's check includes the OS's saving of the AVX registers (XCR0).
  static const bool has = __builtin_cpu_supports("avx");
  return has;
}

MmrlKernels BestMmrlKernels() {
  if (CpuHasAvx()) return {&DotRowsAvx, &DotModulesAvx, &FastExp4Avx, &DetExp4Avx};
  return {&DotRowsSse2, &DotModulesSse2, &FastExp4Sse2, &DetExp4Sse2};
}

}  // namespace mmrl::hunting
