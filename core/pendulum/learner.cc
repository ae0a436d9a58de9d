#include "core/pendulum/learner.h"

#include <atomic>

namespace mmrl::pendulum::learner_detail {
namespace {

// The covariance form's P update for N = 4 (WeightedLearner::UpdateOther):
// U = P - k pphi' (divided by f unless f == 1), column by column in the four
// lanes of a vector (entry (i, j) is P(i,j) - k(i) pphi(j), then / f: the
// scalar loop's operations on each entry, so the same bits); then
// P = (U + U') / 2 off the diagonal, U's own entry on it. In registers: the
// transpose by shuffles. The 16 divisions are 4 vector divisions (2 per
// vector on SSE2, 1 with AVX), which is what the scalar loop waited on.
using V2d = double __attribute__((vector_size(16)));
using V4d = double __attribute__((vector_size(32)));
using V4dU = double __attribute__((vector_size(32), aligned(8)));  // unaligned access
using V2dU = double __attribute__((vector_size(16), aligned(8)));

// Eigen's a.dot(b) of two 4-vectors: the lanes' products summed as
// (0 + 2) + (1 + 3) (its packets of two, then the packet's sum).
__attribute__((always_inline)) inline double Dot4(const V4d& a, const V4d& b) {
  const V4d v = a * b;
  const V2d lo = __builtin_shufflevector(v, v, 0, 1), hi = __builtin_shufflevector(v, v, 2, 3);
  const V2d s = lo + hi;
  return s[0] + s[1];
}

// WeightedLearner<4>::UpdateOther's RLS (covariance form) in the lanes of a
// vector, entry by entry the operations of the Eigen expressions it replaces:
//   e = y - w.dot(phi)
//   pphi = P phi                    (P's columns times phi(j), summed j = 0..3 in order)
//   denom = f + lambda phi.dot(pphi)
//   k = (lambda / denom) pphi,  w += k e
//   U = P - k pphi' (divided by f unless f == 1), entry (i, j) P(i,j) - k(i) pphi(j)
//   P = (U + U') / 2 off the diagonal, U's own entry on it.
// The 16 divisions are 4 vector divisions (2 per vector on SSE2, 1 with AVX):
// the scalar loop waited on them. phi is read entry by entry (it was just
// stored so), P and w in the halves or wholes they were stored in.
__attribute__((always_inline)) inline void Update4Body(double* p, double* w_io,
                                                       const double* phi_in, double y,
                                                       double lambda, double f) {
  const V4d phi = {phi_in[0], phi_in[1], phi_in[2], phi_in[3]};
  const V2d w_lo = *reinterpret_cast<const V2dU*>(w_io);
  const V2d w_hi = *reinterpret_cast<const V2dU*>(w_io + 2);
  const V4d w = __builtin_shufflevector(w_lo, w_hi, 0, 1, 2, 3);
  const double e = y - Dot4(w, phi);
  const V4d p0 = *reinterpret_cast<const V4dU*>(p), p1 = *reinterpret_cast<const V4dU*>(p + 4);
  const V4d p2 = *reinterpret_cast<const V4dU*>(p + 8), p3 = *reinterpret_cast<const V4dU*>(p + 12);
  const V4d pphi = ((p0 * phi[0] + p1 * phi[1]) + p2 * phi[2]) + p3 * phi[3];
  const double denom = f + lambda * Dot4(phi, pphi);
  const V4d k = (lambda / denom) * pphi;
  const V4d w_new = w + k * e;
  *reinterpret_cast<V2dU*>(w_io) = __builtin_shufflevector(w_new, w_new, 0, 1);
  *reinterpret_cast<V2dU*>(w_io + 2) = __builtin_shufflevector(w_new, w_new, 2, 3);
  V4d c0 = p0 - k * pphi[0], c1 = p1 - k * pphi[1], c2 = p2 - k * pphi[2], c3 = p3 - k * pphi[3];
  if (f != 1.0) {
    c0 = c0 / f;
    c1 = c1 / f;
    c2 = c2 / f;
    c3 = c3 / f;
  }
  // Rows of U (U' 's columns): t_j = (c0[j], c1[j], c2[j], c3[j]).
  const V4d lo01 = __builtin_shufflevector(c0, c1, 0, 4, 2, 6);  // c0[0] c1[0] c0[2] c1[2]
  const V4d hi01 = __builtin_shufflevector(c0, c1, 1, 5, 3, 7);  // c0[1] c1[1] c0[3] c1[3]
  const V4d lo23 = __builtin_shufflevector(c2, c3, 0, 4, 2, 6);
  const V4d hi23 = __builtin_shufflevector(c2, c3, 1, 5, 3, 7);
  const V4d t0 = __builtin_shufflevector(lo01, lo23, 0, 1, 4, 5);
  const V4d t1 = __builtin_shufflevector(hi01, hi23, 0, 1, 4, 5);
  const V4d t2 = __builtin_shufflevector(lo01, lo23, 2, 3, 6, 7);
  const V4d t3 = __builtin_shufflevector(hi01, hi23, 2, 3, 6, 7);
  // The pair means; the diagonal is U's own entry (0.5 (u + u) is u but for
  // an overflow).
  *reinterpret_cast<V4dU*>(p) = __builtin_shufflevector(0.5 * (c0 + t0), c0, 4, 1, 2, 3);
  *reinterpret_cast<V4dU*>(p + 4) = __builtin_shufflevector(0.5 * (c1 + t1), c1, 0, 5, 2, 3);
  *reinterpret_cast<V4dU*>(p + 8) = __builtin_shufflevector(0.5 * (c2 + t2), c2, 0, 1, 6, 3);
  *reinterpret_cast<V4dU*>(p + 12) = __builtin_shufflevector(0.5 * (c3 + t3), c3, 0, 1, 2, 7);
}

void Update4Sse2(double* p, double* w, const double* phi, double y, double lambda, double f) {
  Update4Body(p, w, phi, y, lambda, f);
}
__attribute__((target("avx"))) void Update4Avx(double* p, double* w, const double* phi, double y,
                                               double lambda, double f) {
  Update4Body(p, w, phi, y, lambda, f);
}

std::atomic<bool> g_avx_allowed{true};

}  // namespace

void RlsUpdate4(double* p, double* w, const double* phi, double y, double lambda, double f) {
  // GCC's check includes the OS's saving of the AVX registers (XCR0).
  static const bool has_avx = __builtin_cpu_supports("avx");
  if (has_avx && g_avx_allowed.load(std::memory_order_relaxed)) {
    Update4Avx(p, w, phi, y, lambda, f);
  } else {
    Update4Sse2(p, w, phi, y, lambda, f);
  }
}

void AllowWideRlsLanes(bool allowed) { g_avx_allowed.store(allowed); }

}  // namespace mmrl::pendulum::learner_detail
