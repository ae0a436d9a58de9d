// Q-learning told the prey kind (not in the paper; issue 13's oracle
// baseline): one flat Q table per prey kind (SPEC 2.1's update and Gibbs
// selection, eq 33), and in each trial the table of that trial's kind acts and
// learns. It is the modular learner with perfect responsibility: what MMRL and
// CQ-L would reach if inferring the context cost nothing, so the gap between
// them and this agent is the cost of inferring it.
//
// The run tells it the kind at the start of each trial (TellContext, called by
// HuntingRun after BeginTrial for the agents that have it). Its
// responsibilities and likelihoods report the told module as 1 and the
// others as 0 [A]: no module is inferred.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/hunting/agent.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

class OracleQAgent final : public HuntingAgent {
 public:
  // The parameters of flat Q-learning, shared by the tables: gamma, beta, eta.
  using Options = FlatQOptions;
  OracleQAgent(const FlatQOptions& options, int num_states, uint64_t seed);

  void BeginTrial() override {}
  // The trial's prey kind, 0..kNumPreyKinds-1 (hunting_env.h).
  void TellContext(int prey_kind);
  int Act(int state) override;
  // The told table: Q_k(s,u) += eta (r + gamma [not terminal] max_u' Q_k(s',u') - Q_k(s,u)).
  void Update(const Transition& t) override;

  int num_modules() const override { return kNumPreyKinds; }
  std::span<const double> responsibilities() const override { return told_; }
  std::span<const double> likelihoods() const override { return told_; }
  double ModuleValue(int module, int state) const override;
  // "value" of each module (its table's max_u Q_k(s,u)).
  std::vector<SnapshotKind> snapshot_kinds() const override { return {kValueSnapshot}; }
  void Snapshot(const HuntingDynamics& task, int trial,
                std::vector<ModuleSnapshot>* out) const override;

 private:
  const double* Row(int kind, int state) const {
    return &q_[(static_cast<size_t>(kind) * num_states_ + state) * kNumActions];
  }

  FlatQOptions options_;
  int num_states_;
  Rng rng_;
  int kind_ = 0;
  std::array<double, kNumPreyKinds> told_{1, 0, 0, 0};  // one-hot on kind_
  std::vector<double> q_;                               // [kind][state][action], initialised to 0
};
static_assert(HuntingAgentType<OracleQAgent>);

}  // namespace mmrl::hunting
