// The pendulum optimum's cost (core/pendulum/optimum.h): one SolveOptimum on
// the report's grid (216 x 217 nodes, 11 torques, `mmrl report`'s default),
// for a 20-s trial (Figure 7's task, 200 decisions). One item is one solve.
// The checkpointed variant forces the second backward pass that a task too
// large for OptimumGrid::max_stage_bytes takes; the two give the same bits
// (tests/core/pendulum_optimum_test.cc).
#include <benchmark/benchmark.h>

#include "core/pendulum/optimum.h"

namespace mmrl::pendulum {
namespace {

void Solve(benchmark::State& state, size_t max_stage_bytes) {
  PendulumOptions task;
  task.R = 0.05;
  OptimumGrid grid;
  grid.theta_nodes = 216;
  grid.omega_nodes = 217;
  grid.max_stage_bytes = max_stage_bytes;
  for (auto _ : state) {
    const OptimumResult r = SolveOptimum(task, 0, grid);
    benchmark::DoNotOptimize(r.j);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_SolveOptimum(benchmark::State& state) { Solve(state, OptimumGrid{}.max_stage_bytes); }
BENCHMARK(BM_SolveOptimum)->Unit(benchmark::kMillisecond);

void BM_SolveOptimumCheckpointed(benchmark::State& state) { Solve(state, 0); }
BENCHMARK(BM_SolveOptimumCheckpointed)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mmrl::pendulum
