// One run of the hunting task: the trial loop that couples a HuntingEnv to a
// hunting agent. Templated on the concrete (final) agent class so that the
// per-step calls inline; the Run interface hides the type from callers.
//
// Snapshot kinds (values indexed by cell dx + 7 dy, 49 entries unless noted):
//   "value"          every agent: the module's value, V_i(s) or max_u Q_i(s,u);
//                    0 on the caught cell (Figure 3a).
//   "prediction"     MMRL: F_i(.| s = (2,1), u = stay), Figure 3b [A] SPEC 3.

#pragma once

#include <cstdint>
#include <type_traits>

#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/run.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

inline constexpr int kFigure3State = CellIndex(2, 1);  // "current prey position (2,1)"
inline constexpr int kStay = 4;

template <class Agent>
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
    const HuntingDynamics& dyn = env_.dynamics();
    const int modules = agent_.num_modules() > 0 ? agent_.num_modules() : 1;
    for (int i = 0; i < modules; ++i) {
      ModuleSnapshot value{trials_, i, "value", std::vector<double>(kCells, 0.0)};
      for (int c = 0; c < kCells; ++c) {
        value.values[c] = dyn.IsCaught(c) ? 0.0 : agent_.ModuleValue(i, c);
      }
      out->push_back(std::move(value));
      if constexpr (std::is_same_v<Agent, MmrlAgent>) {
        ModuleSnapshot pred{trials_, i, "prediction", std::vector<double>(kCells, 0.0)};
        for (int c = 0; c < kCells; ++c) pred.values[c] = agent_.F(i, kFigure3State, kStay, c);
        out->push_back(std::move(pred));
      }
    }
  }

  const HuntingEnv& env() const { return env_; }
  const Agent& agent() const { return agent_; }

 private:
  HuntingEnv env_;
  Agent agent_;
  int trials_ = 0;
};

}  // namespace mmrl::hunting
