// Modified compositional Q-learning (Singh 1992, as modified in the paper's
// appendix, eqs 49-54; SPEC 2.2): n tabular Q modules mixed by a gate whose
// prior is the temporal-continuity prior of eq 22 and whose posterior weights
// each module by how well it predicts the TD target.
//
// Per step, with lambda(t-1) the previous posterior:
//   g_i(t)   = lambda_i(t-1)^alpha / sum_j lambda_j(t-1)^alpha          (49)
//   Q(x,u)   = sum_i g_i(t) Q_i(x,u)                                    (50)
//   u(t) ~ P(u|x) proportional to exp(beta Q(x,u))                      (51)
//   e_i(t)   = r + gamma max_u Q(x(t+1),u) - Q_i(x(t),u(t))             (52)
//   lambda_i = g_i exp(-e_i^2 / 2 sigma^2) / sum_j (...)                (53-54)
//   Q_i(x(t),u(t)) += eta lambda_i e_i
// [A] The target of eq 52 uses the current gate g(t) (SPEC 2.2): g(t+1)
// depends on lambda(t), which depends on e_i. At a terminal step the max-term
// is 0; a truncation bootstraps.
#pragma once

#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "core/hunting/agent.h"
#include "core/hunting/hunting_env.h"
#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

struct CqlOptions {
  int modules = 4;        // n [P]
  double gamma = 0.9;     // discount factor [P, appendix]
  double beta = 1.0;      // Gibbs inverse temperature, eq 51 [P]
  double alpha = 0.99;    // temporal prior exponent, eq 49 [P: "alpha = 0.99"]
  double sigma = 1.0;     // TD-error likelihood width, eq 53 [A] (sweep {0.5, 1, 2, 5})
  double eta = 0.1;       // learning rate [A]
  double init_sd = 0.01;  // Q_i initialised N(0, init_sd^2) to break symmetry [A]

  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h).
  static constexpr auto Params() {
    using O = CqlOptions;
    return std::tuple{Param("modules", &O::modules), Param("gamma", &O::gamma),
                      Param("beta", &O::beta),       Param("alpha", &O::alpha),
                      Param("sigma", &O::sigma),     Param("eta", &O::eta),
                      Param("init_sd", &O::init_sd)};
  }
};

class CqlAgent final : public HuntingAgent {
 public:
  using Options = CqlOptions;
  static constexpr int kMaxModules = 16;

  CqlAgent(const CqlOptions& options, int num_states, uint64_t seed);

  // [A] lambda_i = 1/n at the start of every trial (the prey kind is redrawn).
  void BeginTrial() override;
  int Act(int state) override;
  void Update(const Transition& t) override;

  int num_modules() const override { return options_.modules; }
  std::span<const double> responsibilities() const override {
    return {lambda_, static_cast<size_t>(options_.modules)};
  }
  std::span<const double> likelihoods() const override {
    return {likelihood_, static_cast<size_t>(options_.modules)};
  }
  double ModuleValue(int module, int state) const override;
  // "value" per module: max_u Q_i(s,u).
  std::vector<SnapshotKind> snapshot_kinds() const override { return {kValueSnapshot}; }
  void Snapshot(const HuntingDynamics& task, int trial,
                std::vector<ModuleSnapshot>* out) const override {
    for (int i = 0; i < options_.modules; ++i) out->push_back(ValueSnapshot(*this, task, trial, i));
  }

  double q(int module, int state, int action) const { return q_[Index(module, state, action)]; }
  std::span<const double> gate() const { return {gate_, static_cast<size_t>(options_.modules)}; }

 private:
  size_t Index(int module, int state, int action) const {
    return (static_cast<size_t>(module) * num_states_ + state) * kNumActions + action;
  }
  // Composite Q(state, u) under the current gate, eq 50.
  void CompositeQ(int state, double* out) const;

  CqlOptions options_;
  int num_states_;
  Rng rng_;
  std::vector<double> q_;  // [module][state][action]
  // log lambda_i up to a constant shared by the modules, shifted so that its
  // maximum is 0 (eqs 49 and 54 normalise, so the constant cancels; no
  // logsumexp is needed).
  double log_lambda_[kMaxModules];
  double lambda_[kMaxModules];
  double likelihood_[kMaxModules];  // exp(-e_i^2 / 2 sigma^2), eq 53
  // g(t+1), eq 49: computed in Update() from the lambda(t) it just made (and
  // in BeginTrial()), so that Act() only mixes and samples.
  double gate_[kMaxModules];
};
static_assert(HuntingAgentType<CqlAgent>);

}  // namespace mmrl::hunting
