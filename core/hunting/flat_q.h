// Flat tabular Q-learning with Gibbs action selection (SPEC 2.1): the
// non-modular baseline of Figure 2 (Watkins 1989).
#pragma once

#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "core/hunting/agent.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_kernels.h"
#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

struct FlatQOptions {
  double gamma = 0.9;  // discount factor [P, appendix]; [A] same as MMRL
  double beta = 1.0;   // Gibbs inverse temperature, eq 33 [P]; [A] same as MMRL
  double eta = 0.1;    // learning rate [A] (SPEC 2.1: sweep {0.05, 0.1, 0.3})

  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h).
  static constexpr auto Params() {
    using O = FlatQOptions;
    return std::tuple{Param("gamma", &O::gamma), Param("beta", &O::beta), Param("eta", &O::eta)};
  }
};

class FlatQAgent final : public HuntingAgent {
 public:
  using Options = FlatQOptions;
  FlatQAgent(const FlatQOptions& options, int num_states, uint64_t seed);

  void BeginTrial() override {}
  int Act(int state) override;
  // Q(s,u) += eta (r + gamma [not terminal] max_u' Q(s',u') - Q(s,u)).
  void Update(const Transition& t) override;

  int num_modules() const override { return 0; }
  std::span<const double> responsibilities() const override { return {}; }
  std::span<const double> likelihoods() const override { return {}; }
  double ModuleValue(int module, int state) const override;
  // "value" (module 0).
  std::vector<SnapshotKind> snapshot_kinds() const override { return {kValueSnapshot}; }
  void Snapshot(const HuntingDynamics& task, int trial,
                std::vector<ModuleSnapshot>* out) const override {
    out->push_back(ValueSnapshot(*this, task, trial, 0));
  }

  double q(int state, int action) const { return q_[state * kNumActions + action]; }

 private:
  double MaxQ(int state) const;

  // The Gibbs weights of one state's row of Q (core/util/gibbs.h), one cache line.
  struct alignas(64) RowWeights {
    double w[kNumActions];
    double sum;
    double qmax;  // max_u Q(s,u), the shift of the weights
  };
  // Recomputes weights_[state] from q_'s row.
  void ComputeWeights(int state);
  // Brings weights_[state] in step with q_ after Q(state, action) changed
  // from old_q.
  void UpdateWeights(int state, int action, double old_q);

  FlatQOptions options_;
  int num_states_;
  Rng rng_;
  Exp4Fn det_exp4_;        // DetExpN of four (core/hunting/mmrl_kernels.h)
  std::vector<double> q_;  // [state][action], initialised to 0
  // [state]: GibbsWeights(q_ row, beta), always in step with q_. Computed in
  // Update() when the row changes, not in Act() when it is sampled: the same
  // numbers, but the exps are off the act -> step -> act dependency chain
  // (the next state's row is rarely the one just updated).
  std::vector<RowWeights> weights_;
};
static_assert(HuntingAgentType<FlatQAgent>);

}  // namespace mmrl::hunting
