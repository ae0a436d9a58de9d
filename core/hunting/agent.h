// The interface every hunting agent implements, so that a run loop (and the
// worker above it) drives flat Q-learning, modified CQ-L and discrete MMRL
// without knowing which one it holds.
//
// Protocol per trial: BeginTrial(); then Act(s) / Update(transition) for each
// step until the environment reports terminated or truncated. An agent owns
// its engine (seeded by the run) and all of its tables; it is not thread-safe.
#pragma once

#include <span>

namespace mmrl::hunting {

struct Transition {
  int state;        // s(t)
  int action;       // u(t)
  double reward;    // r(t)
  int next_state;   // s(t+1)
  bool terminated;  // s(t+1) is terminal: no bootstrap. A truncation is not terminal.
};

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
};

}  // namespace mmrl::hunting
