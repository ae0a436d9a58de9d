// The contract every agent of every experiment satisfies, whatever its task
// (the per-experiment contracts, core/hunting/agent.h and
// core/pendulum/agent.h, add how it acts and learns):
//
//   Options          its configuration: an immutable value with defaults,
//                    Validate() ("" or what is wrong) and a parameter table
//                    (Params(), core/util/params.h) that runner/ converts;
//   num_modules()    0 for a non-modular agent;
//   responsibilities()  lambda_i after the last step, summing to 1 (empty if
//                    non-modular);
//   snapshot_kinds() the snapshots it emits (kind, length, layout): the agent
//                    owns its snapshots, declares them and fills them, and a
//                    snapshot holds, for each module (module 0 alone if
//                    non-modular), one ModuleSnapshot of each declared kind,
//                    in declaration order.
//
// An agent is constructed from (Options, what it knows of the task, seed),
// draws its randomness from its own engine only, and is not thread-safe.
// Every agent states `static_assert(...Agent<X>)` under its class, so a
// broken contract fails where the agent is written, not where it is used.
#pragma once

#include <concepts>
#include <span>
#include <string>
#include <vector>

#include "core/run.h"
#include "core/util/params.h"

namespace mmrl {

template <class A>
concept Agent = requires(const A& a, const typename A::Options& options) {
  requires HasParams<typename A::Options>;
  { options.Validate() } -> std::same_as<std::string>;
  { a.num_modules() } -> std::same_as<int>;
  { a.responsibilities() } -> std::convertible_to<std::span<const double>>;
  { a.snapshot_kinds() } -> std::same_as<std::vector<SnapshotKind>>;
};

}  // namespace mmrl
