// Small numerical helpers shared by the tabular agents: Gibbs (softmax) action
// sampling, eq 33 / eq 51, and normalisation of log-probabilities.
#pragma once

#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"
#include "core/util/rng.h"

namespace mmrl {

inline constexpr int kMaxGibbsActions = 8;

// GibbsWeights (below) with the exponentials of exp_n(x, out, count), which
// sets out[i] = e^x[i] for i < count (`out` may be `x`); count is n - 1
// unless the maximum is not finite (then n). MMRL and flat Q pass an
// exp of four lanes in one AVX register where the CPU has it
// (core/hunting/mmrl_kernels.h), the same bits as FastExpN's or DetExpN's.
template <class ExpN>
inline double GibbsWeightsBy(const double* q, int n, double beta, double* w, ExpN exp_n) {
  MMRL_CHECK(n >= 1 && n <= kMaxGibbsActions, "n = " + std::to_string(n));
  double qmax = q[0];
  int imax = 0;  // the first k holding qmax
  for (int k = 1; k < n; ++k) {
    const bool above = q[k] > qmax;
    qmax = above ? q[k] : qmax;
    imax = above ? k : imax;
  }
  for (int k = 0; k < n; ++k) w[k] = beta * (q[k] - qmax);
  // w[k] = exp(beta (q[k] - qmax)). The maximum's argument is beta 0 = 0 when
  // qmax is finite, and both exps give exp(0) = 1 exactly (tested), so only
  // the other n - 1 are taken, the last argument in the maximum's place: for
  // the 5 hunting actions, one 4-lane evaluation and no scalar tail. Each
  // lane's exp depends on its argument alone (fast_math_test, det_math_test),
  // so the weights are the bits of n exps. A non-finite qmax takes all n.
  if (qmax - qmax == 0) [[likely]] {
    w[imax] = w[n - 1];
    exp_n(w, w, n - 1);
    w[n - 1] = w[imax];
    w[imax] = 1.0;
  } else {
    exp_n(w, w, n);
  }
  double sum = 0;
  for (int k = 0; k < n; ++k) sum += w[k];
  return sum;
}

// The Gibbs weights of q (eqs 33, 51): w[k] = exp(beta (q[k] - max_v q[v])),
// and returns their sum (added in k order). Stable for any q: the maximum is
// subtracted. A pure function of (q, beta), so it can be computed when q
// changes rather than when it is sampled (core/hunting/flat_q.h).
inline double GibbsWeights(const double* q, int n, double beta, double* w) {
  return GibbsWeightsBy(q, n, beta, w,
                        [](const double* x, double* out, int count) { DetExpN(x, out, count); });
}

// GibbsWeights with FastExpN (core/util/fast_math.h: within 2 ulp of DetExp,
// not its bits), for the agents whose step waits on the exponentials (modified
// CQ-L and discrete MMRL: eqs 33, 51). Flat Q and the oracle keep DetExp.
inline double FastGibbsWeights(const double* q, int n, double beta, double* w) {
  return GibbsWeightsBy(q, n, beta, w,
                        [](const double* x, double* out, int count) { FastExpN(x, out, count); });
}

// Draws u with P(u) = w[u] / sum from GibbsWeights' (w, sum), using exactly
// one uniform variate: the first k < n - 1 at which
// U sum - w[0] - ... - w[k] < 0, else n - 1. (A branch-free count of the same
// comparisons was slower on every hunting agent: a predicted branch lets the
// CPU start the next step before the pick is known, and the learned policies
// are predictable enough.)
inline int SampleGibbsWeights(const double* w, int n, double sum, Rng& rng) {
  double u = rng.Uniform() * sum;
  for (int k = 0; k < n - 1; ++k) {
    u -= w[k];
    if (u < 0) return k;
  }
  return n - 1;
}

// Draws u with P(u) = exp(beta q[u]) / sum_v exp(beta q[v]) (eqs 33, 51), using
// exactly one uniform variate.
inline int SampleGibbs(const double* q, int n, double beta, Rng& rng) {
  double w[kMaxGibbsActions];
  const double sum = GibbsWeights(q, n, beta, w);
  return SampleGibbsWeights(w, n, sum, rng);
}

// SampleGibbs with FastGibbsWeights: one uniform variate.
inline int FastSampleGibbs(const double* q, int n, double beta, Rng& rng) {
  double w[kMaxGibbsActions];
  const double sum = FastGibbsWeights(q, n, beta, w);
  return SampleGibbsWeights(w, n, sum, rng);
}

// Turns log-weights into probabilities in place: p[i] = exp(l[i] - logsumexp(l)).
// `log_p` is normalised too (log_p[i] -= logsumexp), so it can be carried over as
// the log of the posterior (eqs 21-22, 54).
inline void NormaliseLog(double* log_p, double* p, int n) {
  double lmax = log_p[0];
  for (int k = 1; k < n; ++k) lmax = log_p[k] > lmax ? log_p[k] : lmax;
  for (int k = 0; k < n; ++k) p[k] = log_p[k] - lmax;
  DetExpN(p, p, n);  // p[k] = DetExp(log_p[k] - lmax)
  double sum = 0;
  for (int k = 0; k < n; ++k) sum += p[k];
  const double lse = lmax + DetLog(sum);
  const double inv = 1.0 / sum;
  for (int k = 0; k < n; ++k) {
    log_p[k] -= lse;
    p[k] *= inv;
  }
}

}  // namespace mmrl
