// Steps per second of the hunting task: the bare environment under a uniformly
// random policy (the baseline), and each agent's full step (act + env step +
// learn). One item = one hunter action. Read the agents' rates as ratios to
// the baseline measured in the same run.
#include <benchmark/benchmark.h>

#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/hunting_run.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/util/rng.h"

namespace mmrl::hunting {
namespace {

void BM_EnvRandomPolicy(benchmark::State& state) {
  HuntingEnv env(HuntingOptions{}, 1);
  Rng rng(2);
  int64_t steps = 0;
  env.Reset();
  for (auto _ : state) {
    if (env.done()) env.Reset();
    const HuntingEnv::StepResult r = env.Step(static_cast<int>(rng.UniformInt(kNumActions)));
    benchmark::DoNotOptimize(r);
    ++steps;
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK(BM_EnvRandomPolicy);

// Whole trials of a learning agent; the first 500 trials are run before timing
// so that the measured trials have the length of a learned policy's.
template <class Agent>
void BM_AgentStep(benchmark::State& state) {
  HuntingRun<Agent> run(HuntingOptions{}, typename Agent::Options{}, 1);
  TrialMetrics m;
  for (int t = 0; t < 500; ++t) run.RunTrial(&m);
  int64_t steps = 0;
  for (auto _ : state) {
    run.RunTrial(&m);
    steps += m.steps;
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK(BM_AgentStep<FlatQAgent>)->Name("BM_AgentStep/flat-q");
BENCHMARK(BM_AgentStep<CqlAgent>)->Name("BM_AgentStep/cql");
BENCHMARK(BM_AgentStep<MmrlAgent>)->Name("BM_AgentStep/mmrl");

}  // namespace
}  // namespace mmrl::hunting
