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
// then, with a switch schedule (SPEC 5.6) and an agent with modules and
// dynamic models (MLQC), Figure 8 in time (issue 13) [A]:
//   right_responsibility  mean over the trial's steps of the posterior
//                         responsibility held by the modules of the trial's
//                         condition (the modules whose a21 at the trial's
//                         start is nearest its g / l: SlopeCondition below)
//   handover_delay        s from the trial's start until they first hold > 0.5
//                         (the trial's length if never: censored)
//   handed_over           1 if they did
//   false_switches        after that, how often they lose the majority for
//                         at least kSwitchHold s although the pendulum did not
//                         change (it changes only between trials)
// followed by the agent's own (MLQC: sigma, riccati_fail_fraction, learned;
// per module a21, a22, b, k, centre, mean responsibility is `responsibility`).
// Traces (t, theta, omega, torque, lambda_i...) only for the trials listed in
// trace_trials.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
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

// The condition (0: {m, l}, 1: {m2, l2}) whose local slope |a21| = g / l a
// module's a21 is nearest on a log scale [A] (Figure 8: 9.8 and 0.98; the
// sign tells the top from the bottom). Also the report's regime of a module.
inline int SlopeCondition(double a21, const PendulumOptions& o) {
  const double s = std::log(std::max(std::abs(a21), 1e-9));
  return std::abs(s - std::log(o.g / o.l)) <= std::abs(s - std::log(o.g / o.l2)) ? 0 : 1;
}

// A loss of the majority counts as a false switch when it lasts this long, s
// [A]: shorter dips are the filtered error's noise, not a reallocation.
inline constexpr double kSwitchHold = 0.25;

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
    if constexpr (requires { agent_.TellCondition(0); }) agent_.TellCondition(env_.condition());
    agent_.BeginTrial(trial);
    Handover handover(*this, o);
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
        if (handover.on) handover.Step(lambda, k);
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
    if (handover.on) handover.Append(steps, o.dt, &out->scalars);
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
  // Figure 8 in time (the header's handover metrics): which modules serve the
  // trial's condition, and the majority's history over the trial.
  struct Handover {
    bool on = false;
    std::array<bool, 64> right{};  // module i serves the trial's condition
    int hold_steps = 1;
    double right_sum = 0;
    int handed_at = -1;  // step at whose end the right modules first held > 0.5
    bool held = false;
    int against = 0;  // consecutive steps the majority has disagreed with `held`
    int false_switches = 0;

    Handover(const PendulumRun& run, const PendulumOptions& o) {
      if constexpr (requires { run.agent_.a21(0); }) {
        on = o.switch_trial > 0 && run.agent_.num_modules() > 0;
        for (int i = 0; on && i < run.agent_.num_modules(); ++i) {
          right[i] = SlopeCondition(run.agent_.a21(i), o) == run.env_.condition();
        }
        hold_steps = std::max(1, static_cast<int>(kSwitchHold / o.dt + 0.5));
      }
    }
    void Step(std::span<const double> lambda, int k) {
      double s = 0;
      for (size_t i = 0; i < lambda.size(); ++i) s += right[i] ? lambda[i] : 0.0;
      right_sum += s;
      const bool now = s > 0.5;
      if (handed_at < 0) {
        if (now) handed_at = k, held = true;
        return;
      }
      against = now == held ? 0 : against + 1;
      if (against >= hold_steps) {
        held = now;
        against = 0;
        if (!held) ++false_switches;
      }
    }
    void Append(int steps, double dt, std::vector<NamedValue>* out) const {
      out->push_back({"right_responsibility", right_sum / steps});
      out->push_back({"handover_delay", (handed_at < 0 ? steps : handed_at + 1) * dt});
      out->push_back({"handed_over", handed_at < 0 ? 0.0 : 1.0});
      out->push_back({"false_switches", static_cast<double>(false_switches)});
    }
  };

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
