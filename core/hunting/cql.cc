#include "core/hunting/cql.h"

#include <algorithm>
#include <cmath>

#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

std::string CqlOptions::Validate() const {
  if (modules < 1 || modules > CqlAgent::kMaxModules) {
    return "modules must be in [1, " + std::to_string(CqlAgent::kMaxModules) + "]";
  }
  if (!(gamma >= 0 && gamma < 1)) return "gamma must be in [0, 1)";
  if (!(beta >= 0 && beta < 1e6)) return "beta must be in [0, 1e6)";
  if (!(alpha >= 0 && alpha <= 1)) return "alpha must be in [0, 1]";
  if (!(sigma > 0 && sigma < 1e6)) return "sigma must be in (0, 1e6)";
  if (!(eta > 0 && eta <= 1)) return "eta must be in (0, 1]";
  if (!(init_sd >= 0 && init_sd < 1e3)) return "init_sd must be in [0, 1e3)";
  return "";
}

CqlAgent::CqlAgent(const CqlOptions& options, int num_states, uint64_t seed)
    : options_(options), num_states_(num_states), rng_(seed) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
  q_.resize(static_cast<size_t>(options_.modules) * num_states_ * kNumActions);
  for (double& v : q_) v = options_.init_sd * rng_.Normal();
  BeginTrial();
}

void CqlAgent::BeginTrial() {
  const int n = options_.modules;
  for (int i = 0; i < n; ++i) {
    lambda_[i] = 1.0 / n;
    log_lambda_[i] = 0;  // log(1/n), up to the shared constant
    gate_[i] = 1.0 / n;  // eq 49 of a uniform lambda
    likelihood_[i] = 0;
  }
}

void CqlAgent::CompositeQ(int state, double* out) const {
  for (int u = 0; u < kNumActions; ++u) out[u] = 0;
  for (int i = 0; i < options_.modules; ++i) {
    const double* row = &q_[Index(i, state, 0)];
    for (int u = 0; u < kNumActions; ++u) out[u] += gate_[i] * row[u];
  }
}

int CqlAgent::Act(int state) {
  // The gate g(t) of eq 49 was made with lambda(t-1) (Update, BeginTrial).
  double q[kNumActions];
  CompositeQ(state, q);
  return FastSampleGibbs(q, kNumActions, options_.beta, rng_);  // eq 51
}

void CqlAgent::Update(const Transition& t) {
  const int n = options_.modules;
  double max_next = 0;
  if (!t.terminated) {
    double q[kNumActions];
    CompositeQ(t.next_state, q);  // [A] with the current gate g(t)
    max_next = *std::max_element(q, q + kNumActions);
  }
  const double target = t.reward + options_.gamma * max_next;
  const double inv_two_var = 1.0 / (2 * options_.sigma * options_.sigma);
  // One batch of 3n exponents, evaluated together (their exps are
  // independent, so they overlap): the fits -e_i^2 / 2 sigma^2 (eq 53), the
  // log posterior log lambda_i(t) (eqs 53-54) and alpha log lambda_i(t), the
  // log of the next gate (eq 49), the last two shifted to a maximum of 0.
  //
  // Change of arithmetic (against a logsumexp in both eq 49 and eq 54): the
  // log weights are carried unnormalised, so the exp(log_p - lse) and the
  // DetLog(sum) of two normalisations per step become one exp per weight and
  // a division by the sum; g and lambda are the same ratios, rounded
  // differently: relative error within about 7 + n/2 ulp of each weight (its
  // exps within 3 ulp of e^x: FastExpN, core/util/fast_math.h, in the
  // numerator and, weighted, in the sum; half an ulp per operation), none carried
  // over (log_lambda_ is exact up to its shift, which eqs 49 and 54 cancel).
  double e[kMaxModules];
  double x[3 * kMaxModules];
  double* fit = x;
  double* log_l = x + n;
  double* log_g = x + 2 * n;
  for (int i = 0; i < n; ++i) {
    e[i] = target - q_[Index(i, t.state, t.action)];  // eq 52
    fit[i] = -e[i] * e[i] * inv_two_var;
    log_l[i] = options_.alpha * log_lambda_[i] + fit[i];  // log g_i(t) + log fit_i, eqs 49, 53
  }
  double lmax = log_l[0];
  for (int i = 1; i < n; ++i) lmax = log_l[i] > lmax ? log_l[i] : lmax;
  for (int i = 0; i < n; ++i) {
    log_l[i] -= lmax;
    log_lambda_[i] = log_l[i];
    log_g[i] = options_.alpha * log_l[i];  // its maximum is alpha 0 = 0
  }
  double y[3 * kMaxModules];
  FastExpN(x, y, 3 * n);
  const double* w_l = y + n;      // lambda_i(t) unnormalised, the largest 1
  const double* w_g = y + 2 * n;  // g_i(t+1) unnormalised, the largest 1
  double sum_l = 0, sum_g = 0;
  for (int i = 0; i < n; ++i) {
    likelihood_[i] = y[i];  // exp(-e_i^2 / 2 sigma^2), eq 53
    sum_l += w_l[i];
    sum_g += w_g[i];
  }
  const double inv_l = 1.0 / sum_l, inv_g = 1.0 / sum_g;
  for (int i = 0; i < n; ++i) {
    lambda_[i] = w_l[i] * inv_l;  // eq 54
    gate_[i] = w_g[i] * inv_g;    // eq 49, for the next step
  }
  for (int i = 0; i < n; ++i) {
    q_[Index(i, t.state, t.action)] += options_.eta * lambda_[i] * e[i];
  }
}

double CqlAgent::ModuleValue(int module, int state) const {
  MMRL_CHECK(module >= 0 && module < options_.modules && state >= 0 && state < num_states_);
  const double* row = &q_[Index(module, state, 0)];
  return *std::max_element(row, row + kNumActions);
}

}  // namespace mmrl::hunting
