// One run of the pendulum task (SPEC 4-7): the trial loop that couples a
// PendulumEnv to a continuous agent (MlqcAgent, ActorCriticAgent; the
// contract is core/pendulum/agent.h). Templated on the agent so that the
// per-step calls inline; the snapshots are the agent's own.
//
// Per step: x = state; u = agent.Act(x) (clipped to Tmax); RK4 integrates
// the step; the agent observes x, u, the reward r(x, u) of eq 47 and thdd:
// by default the true derivative f_w(x, u) at the start of the step [A]
// SPEC 4, optionally the finite difference (w(t + dt) - w(t)) / dt [A].
//
// Per-trial metrics: reward = integral of r dt over the trial; steps; the
// condition (0: {m, l}, 1: {m2, l2}); scalars
//   upright_time          s with |wrap(th - pi)| < pi/4 (SPEC 8)
//   spinning              1 if the net rotation over the second half of the trial is >= 2 turns [A]
//   at_rest_bottom        1 if max |th| over the last 5 s is < 0.3 rad [A] SPEC 5.8
// followed by the agent's own (MLQC: sigma, riccati_fail_fraction, learned;
// per module a21, a22, b, k, centre, mean responsibility is `responsibility`).
// Traces (t, theta, omega, torque, lambda_i...) only for the trials listed in
// trace_trials.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/pendulum/agent.h"
#include "core/pendulum/pendulum_env.h"
#include "core/run.h"
#include "core/util/rng.h"

namespace mmrl::pendulum {

// "lambda_0", "lambda_1", ... with static storage (trace column names).
inline const char* LambdaColumn(int i) {
  static const std::array<std::string, 64> names = [] {
    std::array<std::string, 64> a;
    for (int k = 0; k < 64; ++k) a[k] = "lambda_" + std::to_string(k);
    return a;
  }();
  return names[i].c_str();
}

template <PendulumAgentType Agent>
class PendulumRun final : public Run {
 public:
  PendulumRun(const PendulumOptions& env, const typename Agent::Options& agent, uint64_t seed,
              std::vector<int> trace_trials = {})
      : env_(env, DeriveSeed(seed, kStreamEnv)),
        agent_(agent, TaskInfoOf(env), DeriveSeed(seed, kStreamAgent)),
        trace_trials_(std::move(trace_trials)) {}

  void RunTrial(TrialMetrics* out) override {
    const int n = agent_.num_modules();
    const int trial = trials_ + 1;
    const PendulumOptions& o = env_.options();
    const int steps = o.steps_per_trial();
    const bool trace =
        std::find(trace_trials_.begin(), trace_trials_.end(), trial) != trace_trials_.end();
    out->responsibility.assign(n, 0.0);
    out->likelihood.clear();
    out->trace_columns.clear();
    out->trace.clear();
    if (trace) {
      out->trace_columns = TraceColumns();
      out->trace.reserve(static_cast<size_t>(steps) * out->trace_columns.size());
    }
    env_.Reset(trial);
    agent_.BeginTrial(trial);
    double reward = 0, upright = 0, rest_max = 0, mid_unwrapped = env_.unwrapped_theta();
    const int rest_from = steps - std::min(steps, static_cast<int>(5.0 / o.dt + 0.5));
    for (int k = 0; k < steps; ++k) {
      const PendulumState x = env_.state();
      const double u = env_.Clip(agent_.Act(x));
      if (k == steps / 2) mid_unwrapped = env_.unwrapped_theta();
      PendulumEnv::StartValues start;  // f_w(x, u) and r(x, u) at the step's start
      const PendulumState next = env_.Step(u, &start);
      // SPEC 4 [A]: the true f_w(x, u), or the finite difference over the step.
      const double thdd = o.observed_derivative == ObservedDerivative::kTrue
                              ? start.thdd
                              : (next.omega - x.omega) / o.dt;
      const double r = start.reward;
      reward += r * o.dt;
      if (std::abs(WrapAngle(x.theta - kPi)) < kPi / 4) upright += o.dt;
      if (k >= rest_from) rest_max = std::max(rest_max, std::abs(x.theta));
      agent_.Observe(x, u, thdd, r, next);
      if (n > 0) {  // this step's posterior responsibilities
        const auto lambda = agent_.responsibilities();
        for (int i = 0; i < n; ++i) out->responsibility[i] += lambda[i];
      }
      if (trace) {
        out->trace.insert(out->trace.end(), {k * o.dt, x.theta, x.omega, u});
        const auto lambda = agent_.responsibilities();
        out->trace.insert(out->trace.end(), lambda.begin(), lambda.end());
      }
    }
    const bool spinning = std::abs(env_.unwrapped_theta() - mid_unwrapped) >= 4 * kPi;
    ++trials_;
    out->trial = trials_;
    out->steps = steps;
    out->reward = reward;
    out->terminated = false;
    out->condition = env_.condition();
    for (int i = 0; i < n; ++i) out->responsibility[i] /= steps;
    out->scalars.clear();
    out->scalars.push_back({"upright_time", upright});
    out->scalars.push_back({"spinning", spinning ? 1.0 : 0.0});
    out->scalars.push_back({"at_rest_bottom", rest_max < 0.3 ? 1.0 : 0.0});
    agent_.TrialScalars(&out->scalars);  // before EndTrial: the values in force this trial
    out->module_scalars.resize(n);
    for (int i = 0; i < n; ++i) {
      out->module_scalars[i].clear();
      agent_.ModuleScalars(i, &out->module_scalars[i]);
    }
    agent_.EndTrial(upright);
  }

  int trials_done() const override { return trials_; }
  int num_modules() const override { return agent_.num_modules(); }
  void Snapshot(std::vector<ModuleSnapshot>* out) const override { agent_.Snapshot(trials_, out); }
  std::vector<SnapshotKind> snapshot_kinds() const override { return agent_.snapshot_kinds(); }
  // Always steps_per_trial() steps, never terminal; the condition is the
  // parameter set (0 or 1); responsibilities but no likelihoods; traces
  // as RunTrial writes them.
  TrialShape trial_shape() const override {
    TrialShape shape;
    shape.min_steps = shape.max_steps = env_.options().steps_per_trial();
    shape.can_terminate = false;
    shape.num_conditions = 2;
    shape.responsibility_size = agent_.num_modules();
    shape.likelihood_size = 0;
    shape.trace_columns = TraceColumns();
    return shape;
  }

  const PendulumEnv& env() const { return env_; }
  Agent& agent() { return agent_; }

 private:
  std::vector<const char*> TraceColumns() const {
    std::vector<const char*> columns = {"t", "theta", "omega", "torque"};
    for (int i = 0; i < agent_.num_modules(); ++i) columns.push_back(LambdaColumn(i));
    return columns;
  }

  PendulumEnv env_;
  Agent agent_;
  std::vector<int> trace_trials_;
  int trials_ = 0;
};

}  // namespace mmrl::pendulum
