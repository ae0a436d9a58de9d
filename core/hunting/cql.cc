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
  std::copy(lambda_, lambda_ + options_.modules, gate_);
  std::copy(log_lambda_, log_lambda_ + options_.modules, log_gate_);
}

void CqlAgent::BeginTrial() {
  const int n = options_.modules;
  for (int i = 0; i < n; ++i) {
    lambda_[i] = 1.0 / n;
    log_lambda_[i] = -DetLog(static_cast<double>(n));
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
  // Gate, eq 49, in log space: log g_i = alpha log lambda_i - logsumexp.
  for (int i = 0; i < options_.modules; ++i) log_gate_[i] = options_.alpha * log_lambda_[i];
  NormaliseLog(log_gate_, gate_, options_.modules);
  double q[kNumActions];
  CompositeQ(state, q);
  return SampleGibbs(q, kNumActions, options_.beta, rng_);
}

void CqlAgent::Update(const Transition& t) {
  double max_next = 0;
  if (!t.terminated) {
    double q[kNumActions];
    CompositeQ(t.next_state, q);  // [A] with the current gate g(t)
    max_next = *std::max_element(q, q + kNumActions);
  }
  const double target = t.reward + options_.gamma * max_next;
  const double inv_two_var = 1.0 / (2 * options_.sigma * options_.sigma);
  double e[kMaxModules];
  double log_fit[kMaxModules] = {};  // (initialised: GCC 12 cannot see that only n are read)
  for (int i = 0; i < options_.modules; ++i) {
    e[i] = target - q_[Index(i, t.state, t.action)];            // eq 52
    log_lambda_[i] = log_gate_[i] - e[i] * e[i] * inv_two_var;  // eqs 53-54
    log_fit[i] = -e[i] * e[i] * inv_two_var;
  }
  DetExpN(log_fit, likelihood_, options_.modules);  // DetExp(-e_i^2 / 2 sigma^2), eq 53
  NormaliseLog(log_lambda_, lambda_, options_.modules);
  for (int i = 0; i < options_.modules; ++i) {
    q_[Index(i, t.state, t.action)] += options_.eta * lambda_[i] * e[i];
  }
}

double CqlAgent::ModuleValue(int module, int state) const {
  MMRL_CHECK(module >= 0 && module < options_.modules && state >= 0 && state < num_states_);
  const double* row = &q_[Index(module, state, 0)];
  return *std::max_element(row, row + kNumActions);
}

}  // namespace mmrl::hunting
