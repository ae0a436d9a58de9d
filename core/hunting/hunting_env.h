// The non-stationary hunting task of Section 4 (SPEC section 1).
//
// A hunter and a prey live on a 7x7 torus. The agent observes only the prey's
// position relative to the hunter, d = prey - hunter (mod 7), encoded as the
// state index s = dx + 7*dy. At the start of each trial one of four prey kinds
// (NE, NW, SE, SW) is drawn and fixed for the trial; the prey moves one
// diagonal cell every step. The kind is hidden from the agent: that is what
// makes the task non-stationary and why MMRL needs one module per kind.
//
// State indices: cells 0..48 are the relative positions. Under the
// SIMULTANEOUS and HUNTER_FIRST_ANY rules, cell 0 (prey on the hunter) is the
// terminal "caught" state, leaving 48 live states (the paper says 47; SPEC 1
// explains why that is most likely a typo). Under HUNTER_FIRST the prey can
// step onto the hunter uncaught, so cell 0 is live and index 49 is the caught
// state.
//
// `HuntingDynamics` is the immutable, deterministic model (given the prey
// kind); `HuntingEnv` is one run's mutable episode state. Neither is
// thread-safe; a run owns its own.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <tuple>

#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

inline constexpr int kSize = 7;          // torus side
inline constexpr int kCells = 49;        // relative positions
inline constexpr int kNumActions = 5;    // N, E, S, W, stay
inline constexpr int kNumPreyKinds = 4;  // NE, NW, SE, SW

struct Move {
  int dx;
  int dy;
};

// Hunter actions, index order [A] (SPEC 1): N=(0,+1), E=(+1,0), S=(0,-1), W=(-1,0), stay.
inline constexpr std::array<Move, kNumActions> kActions = {Move{0, 1}, Move{1, 0}, Move{0, -1},
                                                           Move{-1, 0}, Move{0, 0}};
inline constexpr std::array<const char*, kNumActions> kActionNames = {"N", "E", "S", "W", "stay"};
// Prey kinds: NE=(+1,+1), NW=(-1,+1), SE=(+1,-1), SW=(-1,-1).
inline constexpr std::array<Move, kNumPreyKinds> kPreyMoves = {Move{1, 1}, Move{-1, 1}, Move{1, -1},
                                                               Move{-1, -1}};
inline constexpr std::array<const char*, kNumPreyKinds> kPreyNames = {"NE", "NW", "SE", "SW"};

constexpr int Wrap(int v) { return ((v % kSize) + kSize) % kSize; }
constexpr int CellIndex(int dx, int dy) { return Wrap(dx) + kSize * Wrap(dy); }
constexpr int CellX(int cell) { return cell % kSize; }
constexpr int CellY(int cell) { return cell / kSize; }

enum class CatchRule { kSimultaneous, kHunterFirst, kHunterFirstAny };
enum class StartRule { kExcludeHunter, kAnyCell };

inline constexpr EnumName<CatchRule> kCatchRuleNames[] = {
    {CatchRule::kSimultaneous, "SIMULTANEOUS"},
    {CatchRule::kHunterFirst, "HUNTER_FIRST"},
    {CatchRule::kHunterFirstAny, "HUNTER_FIRST_ANY"}};
inline constexpr EnumName<StartRule> kStartRuleNames[] = {
    {StartRule::kExcludeHunter, "EXCLUDE_HUNTER"}, {StartRule::kAnyCell, "ANY_CELL"}};
constexpr std::span<const EnumName<CatchRule>> EnumNames(CatchRule) { return kCatchRuleNames; }
constexpr std::span<const EnumName<StartRule>> EnumNames(StartRule) { return kStartRuleNames; }

struct HuntingOptions {
  // [A] SPEC 1: "simultaneous" is the literal reading of "stepping into the same grid".
  CatchRule catch_rule = CatchRule::kSimultaneous;
  // [A] SPEC 1: the prey never starts on the hunter (no trial starts already caught).
  StartRule start_rule = StartRule::kExcludeHunter;
  int max_steps = 100;       // hunter actions before a trial is truncated [P]
  double catch_reward = 10;  // reward of the catching step [P]; [A] not 10 - 1
  double step_reward = -1;   // reward of every other step [P]

  // An empty string if the options are usable, else what is wrong.
  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h).
  static constexpr auto Params() {
    using O = HuntingOptions;
    return std::tuple{Param("catch_rule", &O::catch_rule), Param("start_rule", &O::start_rule),
                      Param("max_steps", &O::max_steps), Param("catch_reward", &O::catch_reward),
                      Param("step_reward", &O::step_reward)};
  }
};

// The deterministic transition structure for a known prey kind.
class HuntingDynamics {
 public:
  struct Outcome {
    int next_state;
    bool caught;
  };

  explicit HuntingDynamics(CatchRule rule);

  CatchRule rule() const { return rule_; }
  int num_states() const { return num_states_; }  // 49, or 50 under HUNTER_FIRST
  int caught_state() const { return caught_; }    // 0, or 49 under HUNTER_FIRST
  bool IsCaught(int state) const { return state == caught_; }

  Outcome Next(int state, int action, int prey_kind) const {
    return table_[prey_kind][state][action];
  }

 private:
  CatchRule rule_;
  int num_states_;
  int caught_;
  // table_[prey][state][action]; rows of the caught state map to themselves.
  std::array<std::array<std::array<Outcome, kNumActions>, kCells + 1>, kNumPreyKinds> table_;
};

// One run's episodes. Each trial draws the prey kind, then the start cell, from
// the env's own engine, which nothing else draws from, so trial k of two runs
// with the same seed has the same prey and start whatever the agent does.
class HuntingEnv {
 public:
  struct StepResult {
    int state;  // next observation
    double reward;
    bool terminated;  // caught: the next state is terminal, V = 0
    bool truncated;   // time limit reached without a catch: bootstrap through it
  };

  HuntingEnv(const HuntingOptions& options, uint64_t seed);

  const HuntingOptions& options() const { return options_; }
  const HuntingDynamics& dynamics() const { return dynamics_; }
  int num_states() const { return dynamics_.num_states(); }

  // Starts a trial and returns the first observation. Under ANY_CELL a start on
  // the capture cell is a 0-step catch: done() is then already true.
  int Reset();
  StepResult Step(int action);

  int prey_kind() const { return prey_; }
  int steps() const { return steps_; }
  int state() const { return state_; }
  bool done() const { return done_; }

 private:
  HuntingOptions options_;
  HuntingDynamics dynamics_;
  Rng rng_;
  int prey_ = 0;
  int state_ = 0;
  int steps_ = 0;
  bool done_ = true;
};

}  // namespace mmrl::hunting
