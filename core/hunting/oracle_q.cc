#include "core/hunting/oracle_q.h"

#include <algorithm>
#include <string>

#include "core/util/check.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

OracleQAgent::OracleQAgent(const FlatQOptions& options, int num_states, uint64_t seed)
    : options_(options),
      num_states_(num_states),
      rng_(seed),
      q_(static_cast<size_t>(kNumPreyKinds) * num_states * kNumActions, 0.0) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
}

void OracleQAgent::TellContext(int prey_kind) {
  MMRL_CHECK(prey_kind >= 0 && prey_kind < kNumPreyKinds);
  told_[kind_] = 0;
  kind_ = prey_kind;
  told_[kind_] = 1;
}

int OracleQAgent::Act(int state) {
  return SampleGibbs(Row(kind_, state), kNumActions, options_.beta, rng_);
}

void OracleQAgent::Update(const Transition& t) {
  const double* next = Row(kind_, t.next_state);
  const double bootstrap =
      t.terminated ? 0.0 : options_.gamma * *std::max_element(next, next + kNumActions);
  double& q = q_[(static_cast<size_t>(kind_) * num_states_ + t.state) * kNumActions + t.action];
  q += options_.eta * (t.reward + bootstrap - q);
}

double OracleQAgent::ModuleValue(int module, int state) const {
  MMRL_CHECK(module >= 0 && module < kNumPreyKinds && state >= 0 && state < num_states_);
  const double* row = Row(module, state);
  return *std::max_element(row, row + kNumActions);
}

void OracleQAgent::Snapshot(const HuntingDynamics& task, int trial,
                            std::vector<ModuleSnapshot>* out) const {
  for (int k = 0; k < kNumPreyKinds; ++k) out->push_back(ValueSnapshot(*this, task, trial, k));
}

}  // namespace mmrl::hunting
