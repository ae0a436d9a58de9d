// One run of the hunting task: the trial loop that couples a HuntingEnv to a
// hunting agent. Templated on the concrete (final) agent class so that the
// per-step calls inline; the Run interface hides the type from callers.
// The snapshots are the agent's own (core/hunting/agent.h): "value" for
// every agent, "prediction" for MMRL (core/hunting/mmrl_discrete.h).
#pragma once

#include <cstdint>
#include <vector>

#include "core/hunting/agent.h"
#include "core/hunting/hunting_env.h"
#include "core/run.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

template <HuntingAgentType Agent>
class HuntingRun final : public Run {
 public:
  HuntingRun(const HuntingOptions& env, const typename Agent::Options& agent, uint64_t seed)
      : env_(env, DeriveSeed(seed, kStreamEnv)),
        agent_(agent, env_.num_states(), DeriveSeed(seed, kStreamAgent)) {}

  void RunTrial(TrialMetrics* out) override {
    const int n = agent_.num_modules();
    out->responsibility.assign(n, 0.0);
    out->likelihood.assign(n, 0.0);
    int s = env_.Reset();
    agent_.BeginTrial();
    // Oracle agents are told the trial's prey kind (core/hunting/oracle_q.h);
    // the others infer it, or ignore it.
    if constexpr (requires { agent_.TellContext(0); }) agent_.TellContext(env_.prey_kind());
    double reward = 0;
    bool terminated = env_.done();  // a 0-step catch under ANY_CELL
    while (!env_.done()) {
      const int a = agent_.Act(s);
      const HuntingEnv::StepResult step = env_.Step(a);
      agent_.Update(Transition{s, a, step.reward, step.state, step.terminated});
      reward += step.reward;
      terminated = step.terminated;
      if (n > 0) {
        const std::span<const double> lambda = agent_.responsibilities();
        const std::span<const double> fit = agent_.likelihoods();
        for (int i = 0; i < n; ++i) {
          out->responsibility[i] += lambda[i];
          out->likelihood[i] += fit[i];
        }
      }
      s = step.state;
    }
    ++trials_;
    out->trial = trials_;
    out->steps = env_.steps();
    out->reward = reward;
    out->terminated = terminated;
    out->condition = env_.prey_kind();
    const int steps = env_.steps();
    for (int i = 0; i < n; ++i) {
      out->responsibility[i] = steps > 0 ? out->responsibility[i] / steps : 1.0 / n;
      out->likelihood[i] = steps > 0 ? out->likelihood[i] / steps : 0.0;
    }
  }

  int trials_done() const override { return trials_; }
  int num_modules() const override { return agent_.num_modules(); }

  void Snapshot(std::vector<ModuleSnapshot>* out) const override {
    agent_.Snapshot(env_.dynamics(), trials_, out);
  }
  std::vector<SnapshotKind> snapshot_kinds() const override { return agent_.snapshot_kinds(); }
  // Up to max_steps hunter actions, caught or truncated; the prey kind is the
  // condition; both module vectors per module; no traces.
  TrialShape trial_shape() const override {
    TrialShape shape;
    shape.max_steps = env_.options().max_steps;
    shape.num_conditions = kNumPreyKinds;
    shape.responsibility_size = agent_.num_modules();
    shape.likelihood_size = agent_.num_modules();
    return shape;
  }

  const HuntingEnv& env() const { return env_; }
  const Agent& agent() const { return agent_; }

 private:
  HuntingEnv env_;
  Agent agent_;
  int trials_ = 0;
};

}  // namespace mmrl::hunting
