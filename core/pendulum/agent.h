// The contract every pendulum agent satisfies (MlqcAgent, ActorCriticAgent),
// checked at compile time by PendulumRun and by a static_assert under each
// agent: the shared contract of core/agent.h plus the per-step protocol of
// core/pendulum/pendulum_run.h, and what the agent knows of the task.
//
// Protocol per trial k (1-based): BeginTrial(k); per step Act(x) -> torque
// (PendulumRun clips it to Tmax), then Observe(x, torque, thdd, r, x_next);
// after the last step TrialScalars() and ModuleScalars(i) report the values in
// force during the trial, then EndTrial(upright_time in s). Snapshot(trial,
// out) appends the agent's snapshots (core/agent.h) after a trial.
#pragma once

#include <concepts>
#include <cstdint>
#include <vector>

#include "core/agent.h"
#include "core/pendulum/pendulum_env.h"
#include "core/run.h"

namespace mmrl::pendulum {

// What an agent knows about the task (the "task values" b and R are held at).
struct TaskInfo {
  double dt = 0.01;
  double t_max = 5.0;
  double R = 0.1;  // control cost of eq 47
  double b = 1.0;  // 1/(m l^2) of the first condition
  // The first condition's exact linearisation (SPEC 5.7; used by exact_init):
  double g_over_l = 9.8;  // |a21| = g / l at the bottom and the top
  double damping = 0.1;   // -a22 = mu / (m l^2)
  // The schedule's conditions (SPEC 5.6): 2 with a switch schedule, else 1;
  // condition c's exact values are index c (index 0 repeats the fields above).
  // Only the oracle baselines (core/pendulum/mlqc.h) read condition 1's.
  int num_conditions = 1;
  double cond_b[2] = {1.0, 1.0};
  double cond_g_over_l[2] = {9.8, 9.8};
  double cond_damping[2] = {0.1, 0.1};
};
TaskInfo TaskInfoOf(const PendulumOptions& env);

template <class A>
concept PendulumAgentType = Agent<A> &&
    std::constructible_from<A, const typename A::Options&, const TaskInfo&, uint64_t /*seed*/> &&
    requires(A& a, const A& ca, const PendulumState& x, double u, int i,
             std::vector<NamedValue>* values, std::vector<ModuleSnapshot>* snapshots) {
  a.BeginTrial(i);
  { a.Act(x) } -> std::same_as<double>;
  a.Observe(x, u, u, u, x);  // state, torque, observed thdd, reward, next state
  a.EndTrial(u);             // upright time of the trial, s
  ca.TrialScalars(values);
  ca.ModuleScalars(i, values);
  ca.Snapshot(i, snapshots);
};

}  // namespace mmrl::pendulum
