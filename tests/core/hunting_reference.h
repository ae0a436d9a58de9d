// An independent re-implementation of the hunting task's move rules (SPEC 1)
// for the tests: it tracks the absolute positions of the hunter and the prey
// on the 7x7 torus instead of their difference, and spells out the action and
// prey tables again, so a mistake in core/hunting/hunting_env.* does not
// cancel out against the same mistake here.
#pragma once

#include <array>

#include "core/hunting/hunting_env.h"

namespace mmrl::hunting::reference {

struct RefMove {
  int dx;
  int dy;
};

// SPEC 1: N=(0,+1), E=(+1,0), S=(0,-1), W=(-1,0), stay; prey NE, NW, SE, SW.
inline constexpr std::array<RefMove, 5> kRefActions = {RefMove{0, 1}, RefMove{1, 0}, RefMove{0, -1},
                                                       RefMove{-1, 0}, RefMove{0, 0}};
inline constexpr std::array<RefMove, 4> kRefPrey = {RefMove{1, 1}, RefMove{-1, 1}, RefMove{1, -1},
                                                    RefMove{-1, -1}};

// Non-negative remainder mod 7, written without the code under test.
inline int RefMod7(int v) {
  int r = v % 7;
  if (r < 0) r += 7;
  return r;
}

struct RefPos {
  int x;
  int y;
  bool operator==(const RefPos&) const = default;
};

inline RefPos RefAdd(RefPos a, RefMove m) { return {RefMod7(a.x + m.dx), RefMod7(a.y + m.dy)}; }

struct RefOutcome {
  bool caught;
  int dx;  // prey - hunter after the step (meaningless if caught)
  int dy;
};

// One step from relative position (dx, dy). The hunter stands at an arbitrary
// absolute cell (the task is translation invariant, which this also checks).
inline RefOutcome RefStep(CatchRule rule, int dx, int dy, int action, int prey_kind,
                          RefPos hunter = {3, 5}) {
  const RefPos prey = {RefMod7(hunter.x + dx), RefMod7(hunter.y + dy)};
  const RefMove h = kRefActions[action];
  const RefMove p = kRefPrey[prey_kind];
  RefPos hunter2 = RefAdd(hunter, h);
  RefPos prey2 = prey;
  switch (rule) {
    case CatchRule::kSimultaneous:
      prey2 = RefAdd(prey, p);
      if (hunter2 == prey2) return {true, 0, 0};
      break;
    case CatchRule::kHunterFirst:
    case CatchRule::kHunterFirstAny:
      if (hunter2 == prey) return {true, 0, 0};  // the hunter steps onto the prey
      prey2 = RefAdd(prey, p);
      if (rule == CatchRule::kHunterFirstAny && hunter2 == prey2) return {true, 0, 0};
      break;
  }
  return {false, RefMod7(prey2.x - hunter2.x), RefMod7(prey2.y - hunter2.y)};
}

// The same step on state indices: s = dx + 7 dy, the caught index is 0 (49
// under HUNTER_FIRST, where cell 0 is a live state).
inline int RefCaughtIndex(CatchRule rule) { return rule == CatchRule::kHunterFirst ? 49 : 0; }

struct RefIndexOutcome {
  int next_state;
  bool caught;
};

inline RefIndexOutcome RefNext(CatchRule rule, int state, int action, int prey_kind) {
  const RefOutcome o = RefStep(rule, state % 7, state / 7, action, prey_kind);
  if (o.caught) return {RefCaughtIndex(rule), true};
  return {o.dx + 7 * o.dy, false};
}

inline constexpr CatchRule kAllCatchRules[] = {CatchRule::kSimultaneous, CatchRule::kHunterFirst,
                                               CatchRule::kHunterFirstAny};

inline const char* RuleName(CatchRule rule) {
  switch (rule) {
    case CatchRule::kSimultaneous:
      return "simultaneous";
    case CatchRule::kHunterFirst:
      return "hunter_first";
    case CatchRule::kHunterFirstAny:
      return "hunter_first_any";
  }
  return "?";
}

}  // namespace mmrl::hunting::reference
