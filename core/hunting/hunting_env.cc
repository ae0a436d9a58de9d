#include "core/hunting/hunting_env.h"

#include "core/util/check.h"

namespace mmrl::hunting {

std::string HuntingOptions::Validate() const {
  if (max_steps < 1 || max_steps > 1000000) {
    return "max_steps must be in [1, 1000000], got " + std::to_string(max_steps);
  }
  if (!(catch_reward == catch_reward)) return "catch_reward must be a number";
  if (!(step_reward == step_reward)) return "step_reward must be a number";
  return "";
}

HuntingDynamics::HuntingDynamics(CatchRule rule)
    : rule_(rule),
      num_states_(rule == CatchRule::kHunterFirst ? kCells + 1 : kCells),
      caught_(rule == CatchRule::kHunterFirst ? kCells : 0),
      table_{} {
  for (int p = 0; p < kNumPreyKinds; ++p) {
    const Move prey = kPreyMoves[p];
    for (int s = 0; s < num_states_; ++s) {
      for (int a = 0; a < kNumActions; ++a) {
        Outcome& out = table_[p][s][a];
        if (s == caught_) {
          out = {caught_, true};
          continue;
        }
        const Move h = kActions[a];
        const int dx = CellX(s), dy = CellY(s);
        switch (rule_) {
          case CatchRule::kSimultaneous: {
            // d' = d - h + p; caught iff d' = 0 (SPEC 1).
            const int next = CellIndex(dx - h.dx + prey.dx, dy - h.dy + prey.dy);
            out = {next, next == 0};
            break;
          }
          case CatchRule::kHunterFirst:
          case CatchRule::kHunterFirstAny: {
            const int after_hunter = CellIndex(dx - h.dx, dy - h.dy);
            if (after_hunter == 0) {
              out = {caught_, true};
              break;
            }
            const int next = CellIndex(dx - h.dx + prey.dx, dy - h.dy + prey.dy);
            if (rule_ == CatchRule::kHunterFirstAny && next == 0) {
              out = {caught_, true};
            } else {
              out = {next, false};  // under HUNTER_FIRST, cell 0 is a live state
            }
            break;
          }
        }
      }
    }
  }
}

HuntingEnv::HuntingEnv(const HuntingOptions& options, uint64_t seed)
    : options_(options), dynamics_(options.catch_rule), rng_(seed) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
}

int HuntingEnv::Reset() {
  prey_ = static_cast<int>(rng_.UniformInt(kNumPreyKinds));
  if (options_.start_rule == StartRule::kExcludeHunter) {
    state_ = 1 + static_cast<int>(rng_.UniformInt(kCells - 1));  // cells 1..48
  } else {
    state_ = static_cast<int>(rng_.UniformInt(kCells));  // cells 0..48
  }
  steps_ = 0;
  done_ = dynamics_.IsCaught(state_);
  return state_;
}

HuntingEnv::StepResult HuntingEnv::Step(int action) {
  MMRL_CHECK(!done_, "Step() after the trial ended; call Reset()");
  MMRL_CHECK(action >= 0 && action < kNumActions, "action " + std::to_string(action));
  const HuntingDynamics::Outcome out = dynamics_.Next(state_, action, prey_);
  ++steps_;
  state_ = out.next_state;
  StepResult r;
  r.state = state_;
  r.terminated = out.caught;
  r.reward = out.caught ? options_.catch_reward : options_.step_reward;
  r.truncated = !out.caught && steps_ >= options_.max_steps;
  done_ = r.terminated || r.truncated;
  return r;
}

}  // namespace mmrl::hunting
