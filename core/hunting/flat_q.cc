#include "core/hunting/flat_q.h"

#include <algorithm>

#include "core/util/check.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

std::string FlatQOptions::Validate() const {
  if (!(gamma >= 0 && gamma < 1)) return "gamma must be in [0, 1)";
  if (!(beta >= 0 && beta < 1e6)) return "beta must be in [0, 1e6)";
  if (!(eta > 0 && eta <= 1)) return "eta must be in (0, 1]";
  return "";
}

FlatQAgent::FlatQAgent(const FlatQOptions& options, int num_states, uint64_t seed)
    : options_(options),
      num_states_(num_states),
      rng_(seed),
      q_(static_cast<size_t>(num_states) * kNumActions, 0.0) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
}

int FlatQAgent::Act(int state) {
  return SampleGibbs(&q_[state * kNumActions], kNumActions, options_.beta, rng_);
}

double FlatQAgent::MaxQ(int state) const {
  const double* row = &q_[state * kNumActions];
  return *std::max_element(row, row + kNumActions);
}

void FlatQAgent::Update(const Transition& t) {
  const double bootstrap = t.terminated ? 0.0 : options_.gamma * MaxQ(t.next_state);
  double& q = q_[t.state * kNumActions + t.action];
  q += options_.eta * (t.reward + bootstrap - q);
}

double FlatQAgent::ModuleValue(int module, int state) const {
  MMRL_CHECK(module == 0 && state >= 0 && state < num_states_);
  return MaxQ(state);
}

}  // namespace mmrl::hunting
