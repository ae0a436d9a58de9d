// The interface every hunting agent implements, so that a run loop (and the
// worker above it) drives flat Q-learning, modified CQ-L and discrete MMRL
// without knowing which one it holds; and the contract HuntingRun checks at
// compile time (HuntingAgentType: the interface, a `final` class for the
// inlined per-step calls, the shared contract of core/agent.h and the
// constructor).
//
// Protocol per trial: BeginTrial(); then Act(s) / Update(transition) for each
// step until the environment reports terminated or truncated. An agent owns
// its engine (seeded by the run), all of its tables and its snapshots; it is
// not thread-safe.
#pragma once

#include <concepts>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "core/agent.h"
#include "core/hunting/hunting_env.h"
#include "core/run.h"

namespace mmrl::hunting {

struct Transition {
  int state;        // s(t)
  int action;       // u(t)
  double reward;    // r(t)
  int next_state;   // s(t+1)
  bool terminated;  // s(t+1) is terminal: no bootstrap. A truncation is not terminal.
};

// Snapshot kinds of the hunting agents (values indexed by cell dx + 7 dy).
inline constexpr SnapshotKind kValueSnapshot = {
    "value", kCells,
    "the module's value, V_i(s) or max_u Q_i(s,u), by cell; 0 on the caught "
    "cell (Figure 3a)"};

class HuntingAgent {
 public:
  virtual ~HuntingAgent() = default;

  // Called at the start of each trial (resets per-trial state such as lambda).
  virtual void BeginTrial() = 0;
  // Chooses u(t) at state s(t).
  virtual int Act(int state) = 0;
  // Learns from the transition that followed the last Act().
  virtual void Update(const Transition& t) = 0;

  // Number of modules (0 for a non-modular agent).
  virtual int num_modules() const = 0;
  // The current responsibility (posterior) of each module, after the last
  // Update(); empty for a non-modular agent.
  virtual std::span<const double> responsibilities() const = 0;
  // How well each module predicted the last transition, before learning from
  // it (see TrialMetrics::likelihood); empty for a non-modular agent.
  virtual std::span<const double> likelihoods() const = 0;
  // The value of `state` held by `module`: V_i(s) for MMRL, max_u Q_i(s,u) for
  // Q-learners (module 0 for flat Q). Used for Figure 3 snapshots.
  virtual double ModuleValue(int module, int state) const = 0;

  // The snapshot kinds this agent emits (core/agent.h).
  virtual std::vector<SnapshotKind> snapshot_kinds() const = 0;
  // Appends the snapshots after `trial`: for each module (module 0 alone if
  // non-modular), one of each kind of snapshot_kinds(), in that order.
  // `task` says which state is the terminal one.
  virtual void Snapshot(const HuntingDynamics& task, int trial,
                        std::vector<ModuleSnapshot>* out) const = 0;
};

// The "value" snapshot of `module` (kValueSnapshot).
inline ModuleSnapshot ValueSnapshot(const HuntingAgent& agent, const HuntingDynamics& task,
                                    int trial, int module) {
  ModuleSnapshot s{trial, module, kValueSnapshot.kind, std::vector<double>(kCells, 0.0)};
  for (int c = 0; c < kCells; ++c)
    s.values[c] = task.IsCaught(c) ? 0.0 : agent.ModuleValue(module, c);
  return s;
}

// What HuntingRun<A> needs of A.
template <class A>
concept HuntingAgentType = Agent<A> && std::derived_from<A, HuntingAgent> && std::is_final_v<A> &&
    std::constructible_from<A, const typename A::Options&, int /*num_states*/, uint64_t /*seed*/>;

}  // namespace mmrl::hunting
