// Pendulum throughput (issue 4 targets; issue 14: MLQC(2) <= 250 ns, MLQC(8)
// <= 600 ns, actor-critic <= 250 ns per step): one item = one 10-ms pendulum
// step, or one Riccati solve. Compare two builds by running both in turn on
// the same machine (the ratio holds when the machine's speed drifts). The bare RK4 step (zero
// torque) is the baseline of the agents' full steps (act + RK4 step + learn), measured in the same
// run; the Hamiltonian (Eigen 4x4 eigen-decomposition) solver is the baseline of the closed-form
// 2x2 solver MLQC uses.
#include <benchmark/benchmark.h>

#include "core/pendulum/actor_critic.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_env.h"
#include "core/pendulum/pendulum_run.h"
#include "core/pendulum/riccati.h"
#include "core/util/rng.h"

namespace mmrl::pendulum {
namespace {

void BM_Rk4Step(benchmark::State& state) {
  PendulumOptions o;
  PendulumEnv env(o, 1);
  env.Reset(1);
  for (auto _ : state) {
    const PendulumState x = env.Step(0.3);
    benchmark::DoNotOptimize(x);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Rk4Step);

// Whole 20-s trials (2000 steps) of a learning agent after 20 warm-up trials.
template <class Agent>
void AgentSteps(
    benchmark::State& state, const typename Agent::Options& options, PendulumOptions env = [] {
      PendulumOptions e;
      e.R = 0.05;
      return e;
    }()) {
  PendulumRun<Agent> run(env, options, 1);
  TrialMetrics m;
  for (int t = 0; t < 20; ++t) run.RunTrial(&m);
  int64_t steps = 0;
  for (auto _ : state) {
    run.RunTrial(&m);
    steps += m.steps;
  }
  state.SetItemsProcessed(steps);
}
void BM_Mlqc(benchmark::State& state) {
  MlqcOptions o;
  o.modules = static_cast<int>(state.range(0));
  AgentSteps<MlqcAgent>(state, o);
}
BENCHMARK(BM_Mlqc)->Arg(2)->Arg(8)->Unit(benchmark::kMillisecond);
// Figure 8's MLQC(4) (sweeps/figure8.json): the dynamics by covariance RLS
// with forgetting over 10 s, b learned, torque noise, 40-s trials, the switch
// after trial 50 (the trials measured run on from trial 21).
void BM_MlqcRls(benchmark::State& state) {
  const MlqcOptions o = Figure8Mlqc(static_cast<int>(state.range(0)));
  PendulumOptions env;
  env.trial_time = 40;
  env.switch_trial = 50;
  AgentSteps<MlqcAgent>(state, o, env);
}
BENCHMARK(BM_MlqcRls)->Arg(4)->Unit(benchmark::kMillisecond);
void BM_ActorCritic(benchmark::State& state) {
  AgentSteps<ActorCriticAgent>(state, ActorCriticOptions{});
}
BENCHMARK(BM_ActorCritic)->Unit(benchmark::kMillisecond);

std::vector<Care2Problem> Problems() {
  std::vector<Care2Problem> v;
  Rng rng(1);
  for (int i = 0; i < 256; ++i) {
    Care2Problem p;
    p.a21 = 24 * rng.Uniform() - 12;
    p.a22 = rng.Uniform() - 0.5;
    p.b = 1;
    p.Q << (rng.Uniform() < 0.5 ? -1 : 1), 0, 0, 0;
    p.R = 0.05 + 0.1 * rng.Uniform();
    p.tau = 0.75;
    v.push_back(p);
  }
  return v;
}

void BM_RiccatiClosedForm(benchmark::State& state) {
  const std::vector<Care2Problem> ps = Problems();
  size_t i = 0;
  for (auto _ : state) {
    const Care2Solution s = SolveCare2(ps[i++ & 255]);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RiccatiClosedForm);

void BM_RiccatiHamiltonian(benchmark::State& state) {
  const std::vector<Care2Problem> ps = Problems();
  size_t i = 0;
  Eigen::MatrixXd B(2, 1), R(1, 1);
  for (auto _ : state) {
    const Care2Problem& p = ps[i++ & 255];
    Eigen::MatrixXd A(2, 2);
    A << 0, 1, p.a21, p.a22;
    B << 0, p.b;
    R << p.R;
    const CareSolution s = SolveCare(DiscountShift(A, p.tau), B, p.Q, R);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RiccatiHamiltonian);

}  // namespace
}  // namespace mmrl::pendulum
