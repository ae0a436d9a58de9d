// Small numerical helpers shared by the tabular agents: Gibbs (softmax) action
// sampling, eq 33 / eq 51, and normalisation of log-probabilities.
#pragma once

#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/rng.h"

namespace mmrl {

inline constexpr int kMaxGibbsActions = 8;

// Draws u with P(u) = exp(beta q[u]) / sum_v exp(beta q[v]) (eqs 33, 51), using
// exactly one uniform variate. Stable for any q: the maximum is subtracted.
inline int SampleGibbs(const double* q, int n, double beta, Rng& rng) {
  MMRL_CHECK(n >= 1 && n <= kMaxGibbsActions, "n = " + std::to_string(n));
  double qmax = q[0];
  for (int k = 1; k < n; ++k) qmax = q[k] > qmax ? q[k] : qmax;
  double w[kMaxGibbsActions];
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    w[k] = DetExp(beta * (q[k] - qmax));
    sum += w[k];
  }
  double u = rng.Uniform() * sum;
  for (int k = 0; k < n - 1; ++k) {
    u -= w[k];
    if (u < 0) return k;
  }
  return n - 1;
}

// Turns log-weights into probabilities in place: p[i] = exp(l[i] - logsumexp(l)).
// `log_p` is normalised too (log_p[i] -= logsumexp), so it can be carried over as
// the log of the posterior (eqs 21-22, 54).
inline void NormaliseLog(double* log_p, double* p, int n) {
  double lmax = log_p[0];
  for (int k = 1; k < n; ++k) lmax = log_p[k] > lmax ? log_p[k] : lmax;
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    p[k] = DetExp(log_p[k] - lmax);
    sum += p[k];
  }
  const double lse = lmax + DetLog(sum);
  const double inv = 1.0 / sum;
  for (int k = 0; k < n; ++k) {
    log_p[k] -= lse;
    p[k] *= inv;
  }
}

}  // namespace mmrl
