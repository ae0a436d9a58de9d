#include "core/hunting/optimum.h"

#include <limits>

#include "core/util/check.h"

namespace mmrl::hunting {

std::vector<int> MinStepsToCatch(const HuntingDynamics& dynamics, int prey_kind) {
  constexpr int kInf = std::numeric_limits<int>::max() / 2;
  const int n = dynamics.num_states();
  std::vector<int> steps(n, kInf);
  steps[dynamics.caught_state()] = 0;
  // Value iteration on the step count; converges in at most n sweeps because
  // every shortest path visits each state at most once.
  for (bool changed = true; changed;) {
    changed = false;
    for (int s = 0; s < n; ++s) {
      if (dynamics.IsCaught(s)) continue;
      int best = steps[s];
      for (int a = 0; a < kNumActions; ++a) {
        const HuntingDynamics::Outcome out = dynamics.Next(s, a, prey_kind);
        const int via = out.caught ? 1 : 1 + steps[out.next_state];
        if (via < best) best = via;
      }
      if (best < steps[s]) {
        steps[s] = best;
        changed = true;
      }
    }
  }
  for (int s = 0; s < n; ++s) MMRL_CHECK(steps[s] < kInf, "state " + std::to_string(s));
  return steps;
}

Optimum ComputeOptimum(const HuntingOptions& options) {
  const HuntingDynamics dynamics(options.catch_rule);
  Optimum result;
  for (int p = 0; p < kNumPreyKinds; ++p) {
    const std::vector<int> steps = MinStepsToCatch(dynamics, p);
    const int first = options.start_rule == StartRule::kExcludeHunter ? 1 : 0;
    double sum = 0;
    for (int cell = first; cell < kCells; ++cell) sum += steps[cell];
    result.per_kind[p] = sum / (kCells - first);
    result.expected_steps += result.per_kind[p] / kNumPreyKinds;
  }
  return result;
}

}  // namespace mmrl::hunting
