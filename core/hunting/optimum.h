// The theoretical optimum of the hunting task: the dash-dotted line of Figure 2.
//
// With the prey kind known, the task is a deterministic shortest-path problem
// over the relative-position states. Dynamic programming (value iteration on
// the step count) gives the minimal number of hunter actions from every state;
// averaging over the start distribution and the uniform prey kinds gives the
// expected minimal steps per trial. With gamma = 0.9 and rewards +10/-1 the
// discounted-optimal policy takes exactly these minimal steps (SPEC 1), so
// this is also the optimal policy's performance. Pure functions, thread-safe.
#pragma once

#include <array>
#include <vector>

#include "core/hunting/hunting_env.h"

namespace mmrl::hunting {

// min_steps[s] = the fewest hunter actions that catch a prey of `prey_kind`
// from state s (0 for the caught state). Every state can reach a catch.
std::vector<int> MinStepsToCatch(const HuntingDynamics& dynamics, int prey_kind);

struct Optimum {
  double expected_steps = 0;                     // over prey kinds and starts
  std::array<double, kNumPreyKinds> per_kind{};  // over starts, per prey kind
};

// Expected minimal steps per trial under the options' catch and start rules.
Optimum ComputeOptimum(const HuntingOptions& options);

}  // namespace mmrl::hunting
