// Tests of core/hunting/hunting_env.h: torus arithmetic, the transition table
// under each catch rule (against the absolute-position reference in
// hunting_reference.h and against hand-worked cases), rewards, truncation,
// the start distribution and seeding of HuntingEnv, and option validation.
#include "core/hunting/hunting_env.h"

#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/util/rng.h"
#include "tests/core/hunting_reference.h"

namespace mmrl::hunting {
namespace {

using reference::kAllCatchRules;
using reference::RefNext;
using reference::RefStep;
using reference::RuleName;

// Chi-square bounds: accept a statistic up to df + kChiSigmas * sqrt(2 df)
// (its mean plus kChiSigmas standard deviations).
constexpr double kChiSigmas = 5.0;

double ChiSquareBound(int categories) {
  const double df = categories - 1;
  return df + kChiSigmas * std::sqrt(2 * df);
}

double ChiSquare(const std::vector<int>& counts, double expected) {
  double chi2 = 0;
  for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
  return chi2;
}

HuntingOptions Options(CatchRule rule, StartRule start = StartRule::kExcludeHunter,
                       int max_steps = 100) {
  HuntingOptions o;
  o.catch_rule = rule;
  o.start_rule = start;
  o.max_steps = max_steps;
  return o;
}

// Resets `env` until the trial starts with the given prey kind and state.
// Returns false if that did not happen within a generous number of tries.
bool ResetUntil(HuntingEnv& env, int prey_kind, int state) {
  for (int k = 0; k < 100000; ++k) {
    if (env.Reset() == state && env.prey_kind() == prey_kind) return true;
  }
  return false;
}

// ---------------------------------------------------------------- torus ----

TEST(HuntingEnvTest, WrapMapsEveryIntegerIntoZeroToSix) {
  static_assert(Wrap(0) == 0 && Wrap(6) == 6 && Wrap(7) == 0 && Wrap(13) == 6);
  static_assert(Wrap(-1) == 6 && Wrap(-6) == 1 && Wrap(-7) == 0 && Wrap(-8) == 6);
  EXPECT_EQ(Wrap(-13), 1);
  EXPECT_EQ(Wrap(-14), 0);
  EXPECT_EQ(Wrap(-700), 0);
  EXPECT_EQ(Wrap(-701), 6);
  EXPECT_EQ(Wrap(701), 1);
  for (int v = -50; v <= 50; ++v) {
    const int w = Wrap(v);
    ASSERT_GE(w, 0);
    ASSERT_LT(w, kSize);
    ASSERT_EQ((v - w) % kSize, 0) << v;
  }
}

TEST(HuntingEnvTest, CellIndexWrapsNegativeAndLargeOffsets) {
  static_assert(CellIndex(0, 0) == 0);
  static_assert(CellIndex(2, 1) == 9);
  static_assert(CellIndex(-1, -1) == 48);  // (6, 6)
  static_assert(CellIndex(-1, 0) == 6);
  static_assert(CellIndex(0, -1) == 42);
  static_assert(CellIndex(7, 7) == 0);
  EXPECT_EQ(CellIndex(-8, 15), 6 + 7 * 1);
  EXPECT_EQ(CellIndex(-14, -21), 0);
  for (int cell = 0; cell < kCells; ++cell) {
    EXPECT_EQ(CellIndex(CellX(cell), CellY(cell)), cell);
    EXPECT_EQ(CellIndex(CellX(cell) - 7, CellY(cell) + 14), cell);
  }
}

TEST(HuntingEnvTest, ActionAndPreyTablesMatchSpec) {
  for (int a = 0; a < kNumActions; ++a) {
    EXPECT_EQ(kActions[a].dx, reference::kRefActions[a].dx) << kActionNames[a];
    EXPECT_EQ(kActions[a].dy, reference::kRefActions[a].dy) << kActionNames[a];
  }
  for (int p = 0; p < kNumPreyKinds; ++p) {
    EXPECT_EQ(kPreyMoves[p].dx, reference::kRefPrey[p].dx) << kPreyNames[p];
    EXPECT_EQ(kPreyMoves[p].dy, reference::kRefPrey[p].dy) << kPreyNames[p];
  }
}

// ------------------------------------------------------------- dynamics ----

TEST(HuntingDynamicsTest, StateCountAndCaughtIndexPerRule) {
  const HuntingDynamics sim(CatchRule::kSimultaneous);
  EXPECT_EQ(sim.num_states(), 49);
  EXPECT_EQ(sim.caught_state(), 0);
  EXPECT_TRUE(sim.IsCaught(0));
  const HuntingDynamics first(CatchRule::kHunterFirst);
  EXPECT_EQ(first.num_states(), 50);
  EXPECT_EQ(first.caught_state(), 49);
  EXPECT_FALSE(first.IsCaught(0));  // cell 0 is a live state under HUNTER_FIRST
  EXPECT_TRUE(first.IsCaught(49));
  const HuntingDynamics any(CatchRule::kHunterFirstAny);
  EXPECT_EQ(any.num_states(), 49);
  EXPECT_EQ(any.caught_state(), 0);
  for (const HuntingDynamics* d : {&sim, &first, &any}) {
    for (int s = 0; s < d->num_states(); ++s) {
      EXPECT_EQ(d->IsCaught(s), s == d->caught_state()) << s;
    }
  }
}

// Every (rule, prey kind, live state, action) against the reference model.
TEST(HuntingDynamicsTest, EveryTransitionMatchesAbsolutePositionReference) {
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    for (int p = 0; p < kNumPreyKinds; ++p) {
      for (int s = 0; s < dyn.num_states(); ++s) {
        if (dyn.IsCaught(s)) continue;
        for (int a = 0; a < kNumActions; ++a) {
          const HuntingDynamics::Outcome got = dyn.Next(s, a, p);
          const reference::RefIndexOutcome want = RefNext(rule, s, a, p);
          ASSERT_EQ(got.caught, want.caught)
              << RuleName(rule) << " s=" << s << " a=" << kActionNames[a] << " p=" << kPreyNames[p];
          ASSERT_EQ(got.next_state, want.next_state)
              << RuleName(rule) << " s=" << s << " a=" << kActionNames[a] << " p=" << kPreyNames[p];
          ASSERT_EQ(got.caught, dyn.IsCaught(got.next_state));
        }
      }
    }
  }
}

// The reference model itself must not depend on where the hunter stands.
TEST(HuntingDynamicsTest, ReferenceIsTranslationInvariant) {
  for (CatchRule rule : kAllCatchRules) {
    for (int p = 0; p < kNumPreyKinds; ++p) {
      for (int s = 0; s < kCells; ++s) {
        for (int a = 0; a < kNumActions; ++a) {
          const reference::RefOutcome base = RefStep(rule, s % 7, s / 7, a, p, {0, 0});
          for (reference::RefPos h : {reference::RefPos{6, 6}, reference::RefPos{2, 4}}) {
            const reference::RefOutcome o = RefStep(rule, s % 7, s / 7, a, p, h);
            ASSERT_EQ(o.caught, base.caught);
            if (!o.caught) {
              ASSERT_TRUE(o.dx == base.dx && o.dy == base.dy);
            }
          }
        }
      }
    }
  }
}

TEST(HuntingDynamicsTest, CaughtStateIsAbsorbing) {
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    for (int p = 0; p < kNumPreyKinds; ++p) {
      for (int a = 0; a < kNumActions; ++a) {
        const HuntingDynamics::Outcome o = dyn.Next(dyn.caught_state(), a, p);
        EXPECT_EQ(o.next_state, dyn.caught_state());
        EXPECT_TRUE(o.caught);
      }
    }
  }
}

// SIMULTANEOUS: d' = d - h + p, each action worked by hand from d = (2, 1)
// with a NE prey (+1, +1): N -> (3, 1), E -> (2, 2), S -> (3, 3), W -> (4, 2),
// stay -> (3, 2).
TEST(HuntingDynamicsTest, SimultaneousHandWorkedMoves) {
  const HuntingDynamics dyn(CatchRule::kSimultaneous);
  constexpr int kNE = 0;
  const int d = CellIndex(2, 1);
  EXPECT_EQ(dyn.Next(d, 0, kNE).next_state, CellIndex(3, 1));
  EXPECT_EQ(dyn.Next(d, 1, kNE).next_state, CellIndex(2, 2));
  EXPECT_EQ(dyn.Next(d, 2, kNE).next_state, CellIndex(3, 3));
  EXPECT_EQ(dyn.Next(d, 3, kNE).next_state, CellIndex(4, 2));
  EXPECT_EQ(dyn.Next(d, 4, kNE).next_state, CellIndex(3, 2));
  // Across the seam: from (6, 6) = (-1, -1) with SW (-1, -1), E gives (-3, -2) = (4, 5).
  EXPECT_EQ(dyn.Next(CellIndex(6, 6), 1, 3).next_state, CellIndex(4, 5));
  // A catch: d = (-1, -1) and NE prey, stay: d' = 0.
  EXPECT_EQ(dyn.Next(CellIndex(-1, -1), 4, kNE).next_state, 0);
  EXPECT_TRUE(dyn.Next(CellIndex(-1, -1), 4, kNE).caught);
  // The hunter stepping onto the prey's old cell is no catch under this rule:
  // d = (1, 0), E, NE prey: d' = (0 + 1, 0 + 1) = (1, 1).
  EXPECT_FALSE(dyn.Next(CellIndex(1, 0), 1, kNE).caught);
  EXPECT_EQ(dyn.Next(CellIndex(1, 0), 1, kNE).next_state, CellIndex(1, 1));
  // Catch iff h = d + p: from d = (0, -1) with NE, only E = (1, 0) catches.
  for (int a = 0; a < kNumActions; ++a) {
    EXPECT_EQ(dyn.Next(CellIndex(0, -1), a, kNE).caught, a == 1) << kActionNames[a];
  }
}

// HUNTER_FIRST: the hunter moves; catch iff d - h = 0 (caught index 49).
// Otherwise the prey moves, and landing on the hunter is the live state 0.
TEST(HuntingDynamicsTest, HunterFirstHandWorkedMoves) {
  const HuntingDynamics dyn(CatchRule::kHunterFirst);
  constexpr int kNE = 0, kSW = 3;
  // d = (1, 0), E: the hunter lands on the prey whatever the prey does.
  for (int p = 0; p < kNumPreyKinds; ++p) {
    EXPECT_TRUE(dyn.Next(CellIndex(1, 0), 1, p).caught);
    EXPECT_EQ(dyn.Next(CellIndex(1, 0), 1, p).next_state, 49);
  }
  // d = (1, 1), SW prey, stay: the prey steps onto the hunter: live cell 0.
  EXPECT_FALSE(dyn.Next(CellIndex(1, 1), 4, kSW).caught);
  EXPECT_EQ(dyn.Next(CellIndex(1, 1), 4, kSW).next_state, 0);
  // From cell 0, stay catches (d - h = 0) for every prey kind ...
  for (int p = 0; p < kNumPreyKinds; ++p) {
    EXPECT_TRUE(dyn.Next(0, 4, p).caught);
    EXPECT_EQ(dyn.Next(0, 4, p).next_state, 49);
  }
  // ... and a move lets the prey go: from 0, N, SW gives (0-0-1, 0-1-1) = (-1, -2).
  EXPECT_FALSE(dyn.Next(0, 0, kSW).caught);
  EXPECT_EQ(dyn.Next(0, 0, kSW).next_state, CellIndex(-1, -2));
  // The case that SIMULTANEOUS catches is not a catch here: d = (-1, -1), NE, stay.
  EXPECT_FALSE(dyn.Next(CellIndex(-1, -1), 4, kNE).caught);
  EXPECT_EQ(dyn.Next(CellIndex(-1, -1), 4, kNE).next_state, 0);
}

// HUNTER_FIRST_ANY: as HUNTER_FIRST, but the prey stepping onto the hunter is
// also a catch (caught index 0).
TEST(HuntingDynamicsTest, HunterFirstAnyHandWorkedMoves) {
  const HuntingDynamics dyn(CatchRule::kHunterFirstAny);
  constexpr int kNE = 0, kSW = 3;
  EXPECT_TRUE(dyn.Next(CellIndex(1, 0), 1, kNE).caught);
  EXPECT_EQ(dyn.Next(CellIndex(1, 0), 1, kNE).next_state, 0);
  EXPECT_TRUE(dyn.Next(CellIndex(1, 1), 4, kSW).caught);
  EXPECT_EQ(dyn.Next(CellIndex(1, 1), 4, kSW).next_state, 0);
  EXPECT_TRUE(dyn.Next(CellIndex(-1, -1), 4, kNE).caught);
  // No catch: d = (2, 1), N, NE: hunter at (0, 1), prey at (3, 2): d' = (3, 1).
  EXPECT_FALSE(dyn.Next(CellIndex(2, 1), 0, kNE).caught);
  EXPECT_EQ(dyn.Next(CellIndex(2, 1), 0, kNE).next_state, CellIndex(3, 1));
}

// From each live state, the number of catching actions is fixed by the rule:
// SIMULTANEOUS catches iff h = d + p (one action exactly when d + p is an
// action); HUNTER_FIRST iff h = d; HUNTER_FIRST_ANY iff h = d or h = d + p.
TEST(HuntingDynamicsTest, OneStepCatchesFollowTheRuleAlgebra) {
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    for (int p = 0; p < kNumPreyKinds; ++p) {
      const Move pm = kPreyMoves[p];
      for (int s = 0; s < kCells; ++s) {
        if (dyn.IsCaught(s)) continue;
        for (int a = 0; a < kNumActions; ++a) {
          const Move h = kActions[a];
          const bool h_is_d = CellIndex(h.dx, h.dy) == s;
          const bool h_is_d_plus_p =
              CellIndex(h.dx, h.dy) == CellIndex(CellX(s) + pm.dx, CellY(s) + pm.dy);
          bool want = false;
          if (rule == CatchRule::kSimultaneous) want = h_is_d_plus_p;
          if (rule == CatchRule::kHunterFirst) want = h_is_d;
          if (rule == CatchRule::kHunterFirstAny) want = h_is_d || h_is_d_plus_p;
          ASSERT_EQ(dyn.Next(s, a, p).caught, want)
              << RuleName(rule) << " s=" << s << " a=" << a << " p=" << p;
        }
      }
    }
  }
}

// --------------------------------------------------------- the episodes ----

// Random play under every rule: each step follows the dynamics, pays +10 on
// the catching step and -1 on every other, terminated and truncated are
// exclusive, and truncation happens exactly at max_steps.
TEST(HuntingEnvTest, StepsFollowDynamicsWithSpecRewards) {
  for (CatchRule rule : kAllCatchRules) {
    HuntingEnv env(Options(rule, StartRule::kExcludeHunter, 30), 17);
    Rng policy(4);
    int catches = 0, truncations = 0;
    for (int trial = 0; trial < 300; ++trial) {
      int s = env.Reset();
      ASSERT_FALSE(env.done());
      ASSERT_EQ(env.steps(), 0);
      ASSERT_EQ(env.state(), s);
      while (!env.done()) {
        const int a = static_cast<int>(policy.UniformInt(kNumActions));
        const reference::RefIndexOutcome want = RefNext(rule, s, a, env.prey_kind());
        const int steps_before = env.steps();
        const HuntingEnv::StepResult r = env.Step(a);
        ASSERT_EQ(env.steps(), steps_before + 1);
        ASSERT_EQ(r.state, want.next_state);
        ASSERT_EQ(env.state(), r.state);
        ASSERT_EQ(r.terminated, want.caught);
        ASSERT_EQ(r.reward, want.caught ? 10.0 : -1.0);
        ASSERT_FALSE(r.terminated && r.truncated);
        ASSERT_EQ(r.truncated, !want.caught && env.steps() == 30);
        ASSERT_EQ(env.done(), r.terminated || r.truncated);
        catches += r.terminated;
        truncations += r.truncated;
        s = r.state;
      }
    }
    // Both endings occur, so both branches above were exercised.
    EXPECT_GT(catches, 0) << RuleName(rule);
    EXPECT_GT(truncations, 0) << RuleName(rule);
  }
}

TEST(HuntingEnvTest, RewardsComeFromOptions) {
  HuntingOptions o = Options(CatchRule::kSimultaneous);
  o.catch_reward = 3.5;
  o.step_reward = -0.25;
  HuntingEnv env(o, 5);
  constexpr int kNE = 0;
  ASSERT_TRUE(ResetUntil(env, kNE, CellIndex(2, 1)));
  // From (2, 1) with NE: stay -> (3, 2), not a catch.
  HuntingEnv::StepResult r = env.Step(4);
  EXPECT_EQ(r.reward, -0.25);
  EXPECT_EQ(r.state, CellIndex(3, 2));
  ASSERT_TRUE(ResetUntil(env, kNE, CellIndex(-1, -1)));
  r = env.Step(4);  // (-1, -1) + (1, 1) = 0: caught
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reward, 3.5);
}

// The time limit is a truncation: at step max_steps without a catch,
// truncated = true and terminated = false; the state is a live state.
TEST(HuntingEnvTest, TimeLimitIsTruncationNotTermination) {
  for (CatchRule rule : kAllCatchRules) {
    for (int max_steps : {1, 3, 100}) {
      HuntingEnv env(Options(rule, StartRule::kExcludeHunter, max_steps), 23);
      int s = env.Reset();
      for (int k = 1; k <= max_steps; ++k) {
        // Any action that does not catch (at most two of the five catch).
        int a = 0;
        while (env.dynamics().Next(s, a, env.prey_kind()).caught) ++a;
        ASSERT_LT(a, kNumActions);
        const HuntingEnv::StepResult r = env.Step(a);
        ASSERT_FALSE(r.terminated);
        ASSERT_EQ(r.reward, -1.0);
        ASSERT_EQ(r.truncated, k == max_steps) << RuleName(rule) << " step " << k;
        ASSERT_EQ(env.done(), k == max_steps);
        ASSERT_FALSE(env.dynamics().IsCaught(r.state));
        s = r.state;
      }
      EXPECT_EQ(env.steps(), max_steps);
    }
  }
}

// A catch on the last allowed step is a termination, not a truncation.
TEST(HuntingEnvTest, CatchOnLastAllowedStepIsTermination) {
  HuntingEnv env(Options(CatchRule::kSimultaneous, StartRule::kExcludeHunter, 1), 29);
  constexpr int kSE = 2;  // (+1, -1): from d = (-1, 1), stay catches
  ASSERT_TRUE(ResetUntil(env, kSE, CellIndex(-1, 1)));
  const HuntingEnv::StepResult r = env.Step(4);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 10.0);
  EXPECT_EQ(r.state, 0);
  EXPECT_TRUE(env.done());
}

TEST(HuntingEnvTest, ResetStartsAFreshTrialAfterTruncation) {
  HuntingEnv env(Options(CatchRule::kSimultaneous, StartRule::kExcludeHunter, 1), 31);
  for (int trial = 0; trial < 50; ++trial) {
    env.Reset();
    EXPECT_EQ(env.steps(), 0);
    EXPECT_FALSE(env.done());
    env.Step(trial % kNumActions);
    EXPECT_TRUE(env.done());
    EXPECT_EQ(env.steps(), 1);
  }
}

TEST(HuntingEnvDeathTest, StepAfterTrialEndedAborts) {
  HuntingEnv env(Options(CatchRule::kSimultaneous, StartRule::kExcludeHunter, 1), 1);
  env.Reset();
  env.Step(0);
  ASSERT_TRUE(env.done());
  EXPECT_DEATH(env.Step(0), "after the trial ended");
}

TEST(HuntingEnvDeathTest, StepBeforeFirstResetAborts) {
  HuntingEnv env(Options(CatchRule::kSimultaneous), 1);
  EXPECT_DEATH(env.Step(0), "after the trial ended");
}

TEST(HuntingEnvDeathTest, OutOfRangeActionAborts) {
  HuntingEnv env(Options(CatchRule::kSimultaneous), 1);
  env.Reset();
  EXPECT_DEATH(env.Step(5), "action 5");
  EXPECT_DEATH(env.Step(-1), "action -1");
}

TEST(HuntingEnvDeathTest, InvalidOptionsAbortConstruction) {
  EXPECT_DEATH(HuntingEnv(Options(CatchRule::kSimultaneous, StartRule::kExcludeHunter, 0), 1),
               "max_steps");
}

// ----------------------------------------------------------- the starts ----

// EXCLUDE_HUNTER: never cell 0; all 48 cells, all 4 kinds and all 192 pairs
// drawn uniformly (chi-square within its mean plus kChiSigmas sd).
TEST(HuntingEnvTest, ExcludeHunterStartsAreUniformOverTheOther48Cells) {
  constexpr int kResets = 48000;
  HuntingEnv env(Options(CatchRule::kSimultaneous), 2024);
  std::vector<int> cells(kCells - 1, 0), kinds(kNumPreyKinds, 0);
  std::vector<int> pairs((kCells - 1) * kNumPreyKinds, 0);
  for (int k = 0; k < kResets; ++k) {
    const int s = env.Reset();
    ASSERT_GE(s, 1);
    ASSERT_LT(s, kCells);
    ASSERT_FALSE(env.done());
    ASSERT_GE(env.prey_kind(), 0);
    ASSERT_LT(env.prey_kind(), kNumPreyKinds);
    ++cells[s - 1];
    ++kinds[env.prey_kind()];
    ++pairs[(s - 1) * kNumPreyKinds + env.prey_kind()];
  }
  for (int c = 0; c < kCells - 1; ++c) EXPECT_GT(cells[c], 0) << "cell " << c + 1;
  EXPECT_LT(ChiSquare(cells, kResets / 48.0), ChiSquareBound(48));
  EXPECT_LT(ChiSquare(kinds, kResets / 4.0), ChiSquareBound(4));
  EXPECT_LT(ChiSquare(pairs, kResets / 192.0), ChiSquareBound(192));
}

// The start rule is independent of the catch rule: under HUNTER_FIRST, where
// cell 0 is live, EXCLUDE_HUNTER still never starts on the hunter.
TEST(HuntingEnvTest, ExcludeHunterNeverStartsOnHunterUnderHunterFirst) {
  HuntingEnv env(Options(CatchRule::kHunterFirst), 7);
  for (int k = 0; k < 5000; ++k) ASSERT_NE(env.Reset(), 0);
}

// ANY_CELL: all 49 cells uniform; a start on cell 0 is a 0-step catch under
// SIMULTANEOUS and HUNTER_FIRST_ANY, but a live start under HUNTER_FIRST.
TEST(HuntingEnvTest, AnyCellStartsCoverAll49CellsAndCell0IsAZeroStepCatch) {
  constexpr int kResets = 49000;
  for (CatchRule rule : kAllCatchRules) {
    HuntingEnv env(Options(rule, StartRule::kAnyCell), 77);
    std::vector<int> cells(kCells, 0);
    for (int k = 0; k < kResets; ++k) {
      const int s = env.Reset();
      ASSERT_GE(s, 0);
      ASSERT_LT(s, kCells);
      ++cells[s];
      ASSERT_EQ(env.steps(), 0);
      if (s == 0) {
        ASSERT_EQ(env.done(), rule != CatchRule::kHunterFirst) << RuleName(rule);
      } else {
        ASSERT_FALSE(env.done());
      }
    }
    EXPECT_GT(cells[0], 0);
    EXPECT_LT(ChiSquare(cells, kResets / 49.0), ChiSquareBound(49)) << RuleName(rule);
  }
}

TEST(HuntingEnvDeathTest, StepAfterZeroStepCatchAborts) {
  HuntingEnv env(Options(CatchRule::kSimultaneous, StartRule::kAnyCell), 3);
  bool found = false;
  for (int k = 0; k < 10000 && !found; ++k) found = env.Reset() == 0;
  ASSERT_TRUE(found);
  ASSERT_TRUE(env.done());
  EXPECT_DEATH(env.Step(4), "after the trial ended");
}

// The env's engine is used by Reset only: the (prey, start) sequence depends
// on the seed alone, not on the actions taken in between.
TEST(HuntingEnvTest, SameSeedGivesSamePreyAndStartSequence) {
  HuntingEnv a(Options(CatchRule::kSimultaneous), 99);
  HuntingEnv b(Options(CatchRule::kSimultaneous), 99);
  HuntingEnv c(Options(CatchRule::kSimultaneous), 100);
  Rng policy(1);
  int differ = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const int sa = a.Reset();
    const int sb = b.Reset();
    const int sc = c.Reset();
    ASSERT_EQ(sa, sb) << trial;
    ASSERT_EQ(a.prey_kind(), b.prey_kind()) << trial;
    differ += sa != sc || a.prey_kind() != c.prey_kind();
    // b plays a few steps; a does not act at all.
    for (int k = 0; k < 1 + trial % 5 && !b.done(); ++k) {
      b.Step(static_cast<int>(policy.UniformInt(kNumActions)));
    }
  }
  // Another seed gives another sequence: P(same pair) = 1/192 per trial.
  EXPECT_GT(differ, 900);
}

// ------------------------------------------------------------ validation ----

TEST(HuntingOptionsTest, ValidateAcceptsDefaultsAndRejectsNonPositiveMaxSteps) {
  EXPECT_EQ(HuntingOptions{}.Validate(), "");
  HuntingOptions o;
  EXPECT_EQ(o.max_steps, 100);
  EXPECT_EQ(o.catch_reward, 10.0);
  EXPECT_EQ(o.step_reward, -1.0);
  EXPECT_EQ(o.catch_rule, CatchRule::kSimultaneous);
  EXPECT_EQ(o.start_rule, StartRule::kExcludeHunter);
  for (int bad : {0, -1, -100, 1000001}) {
    o.max_steps = bad;
    EXPECT_NE(o.Validate().find("max_steps"), std::string::npos) << bad;
  }
  for (int good : {1, 2, 1000000}) {
    o.max_steps = good;
    EXPECT_EQ(o.Validate(), "") << good;
  }
}

TEST(HuntingOptionsTest, ValidateRejectsNanRewards) {
  HuntingOptions o;
  o.catch_reward = std::nan("");
  EXPECT_NE(o.Validate(), "");
  o = HuntingOptions{};
  o.step_reward = std::nan("");
  EXPECT_NE(o.Validate(), "");
}

}  // namespace
}  // namespace mmrl::hunting
