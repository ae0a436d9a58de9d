// Tests of core/hunting/optimum.h: the known-direction optimum of Figure 2
// (SPEC 1 and 8), its per-start histogram, and MinStepsToCatch against an
// exhaustive search over action sequences on the independent
// absolute-position model of hunting_reference.h.
#include "core/hunting/optimum.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "tests/core/hunting_reference.h"

namespace mmrl::hunting {
namespace {

using reference::kAllCatchRules;
using reference::RefStep;
using reference::RuleName;

// The optimum is a ratio of small integers; the only error is the rounding of
// the average over the four prey kinds.
constexpr double kRationalTol = 1e-14;
// Value iteration below converges geometrically; it is run to this precision.
constexpr double kValueTol = 1e-10;
// Depth of the exhaustive search. No state needs more than 5 steps under any
// rule, so depth 7 leaves a margin and still shows every state catchable.
constexpr int kSearchDepth = 7;

HuntingOptions Options(CatchRule rule, StartRule start = StartRule::kExcludeHunter) {
  HuntingOptions o;
  o.catch_rule = rule;
  o.start_rule = start;
  return o;
}

// Is there an action sequence of exactly `depth` steps (or fewer) that catches
// the prey from relative position (dx, dy)? Enumerates all 5^depth sequences
// (pruned only by the catch ending the search).
bool CatchableWithin(CatchRule rule, int dx, int dy, int prey_kind, int depth) {
  if (depth == 0) return false;
  for (int a = 0; a < 5; ++a) {
    const reference::RefOutcome o = RefStep(rule, dx, dy, a, prey_kind);
    if (o.caught) return true;
    if (CatchableWithin(rule, o.dx, o.dy, prey_kind, depth - 1)) return true;
  }
  return false;
}

// The fewest actions that catch the prey by exhaustive iterative deepening; -1
// if none within kSearchDepth.
int BruteForceMinSteps(CatchRule rule, int dx, int dy, int prey_kind) {
  for (int depth = 1; depth <= kSearchDepth; ++depth) {
    if (CatchableWithin(rule, dx, dy, prey_kind, depth)) return depth;
  }
  return -1;
}

TEST(OptimumTest, SimultaneousIs146Over48) {
  const Optimum opt = ComputeOptimum(Options(CatchRule::kSimultaneous));
  EXPECT_NEAR(opt.expected_steps, 146.0 / 48, kRationalTol);
  EXPECT_NEAR(opt.expected_steps, 3.0417, 5e-5);  // the Fig. 2 dash-dotted line
  for (int p = 0; p < kNumPreyKinds; ++p) EXPECT_EQ(opt.per_kind[p], 146.0 / 48) << p;
}

TEST(OptimumTest, HunterFirstIs150Over48) {
  const Optimum opt = ComputeOptimum(Options(CatchRule::kHunterFirst));
  EXPECT_NEAR(opt.expected_steps, 150.0 / 48, kRationalTol);
  for (int p = 0; p < kNumPreyKinds; ++p) EXPECT_EQ(opt.per_kind[p], 150.0 / 48) << p;
}

TEST(OptimumTest, HunterFirstAnyIs130Over48) {
  const Optimum opt = ComputeOptimum(Options(CatchRule::kHunterFirstAny));
  EXPECT_NEAR(opt.expected_steps, 130.0 / 48, kRationalTol);
  for (int p = 0; p < kNumPreyKinds; ++p) EXPECT_EQ(opt.per_kind[p], 130.0 / 48) << p;
}

// With the 49-cell start, the coincident start is a 0-step catch: the same 146
// steps are spread over 49 starts (SPEC 1: 2.9796).
TEST(OptimumTest, SimultaneousAnyCellIs146Over49) {
  const Optimum opt = ComputeOptimum(Options(CatchRule::kSimultaneous, StartRule::kAnyCell));
  EXPECT_NEAR(opt.expected_steps, 146.0 / 49, kRationalTol);
  EXPECT_NEAR(opt.expected_steps, 2.9796, 5e-5);
  for (int p = 0; p < kNumPreyKinds; ++p) EXPECT_EQ(opt.per_kind[p], 146.0 / 49) << p;
}

// Derived, not in the SPEC table: under HUNTER_FIRST the coincident start is
// live and `stay` catches from it in one step (151/49); under
// HUNTER_FIRST_ANY it is a 0-step catch (130/49).
TEST(OptimumTest, AnyCellStartUnderHunterFirstRules) {
  EXPECT_NEAR(ComputeOptimum(Options(CatchRule::kHunterFirst, StartRule::kAnyCell)).expected_steps,
              151.0 / 49, kRationalTol);
  EXPECT_NEAR(
      ComputeOptimum(Options(CatchRule::kHunterFirstAny, StartRule::kAnyCell)).expected_steps,
      130.0 / 49, kRationalTol);
}

// SPEC 1: 1 step x5, 2 x10, 3 x15, 4 x14, 5 x4; max 5, for every prey kind.
// The other rules never need more than 5 (HUNTER_FIRST) or 4 (_ANY) steps.
TEST(OptimumTest, SimultaneousPerStartHistogram) {
  const HuntingDynamics dyn(CatchRule::kSimultaneous);
  const std::map<int, int> want = {{1, 5}, {2, 10}, {3, 15}, {4, 14}, {5, 4}};
  for (int p = 0; p < kNumPreyKinds; ++p) {
    const std::vector<int> steps = MinStepsToCatch(dyn, p);
    ASSERT_EQ(steps.size(), 49u);
    EXPECT_EQ(steps[0], 0);
    std::map<int, int> got;
    for (int s = 1; s < kCells; ++s) ++got[steps[s]];
    EXPECT_EQ(got, want) << kPreyNames[p];
  }
  for (auto [rule, max_steps] :
       {std::pair{CatchRule::kHunterFirst, 5}, std::pair{CatchRule::kHunterFirstAny, 4}}) {
    for (int p = 0; p < kNumPreyKinds; ++p) {
      const std::vector<int> steps = MinStepsToCatch(HuntingDynamics(rule), p);
      EXPECT_EQ(*std::max_element(steps.begin(), steps.end()), max_steps) << RuleName(rule);
    }
  }
}

// SPEC 8 (Fig. 3 criterion): the one-step starts of prey p are the five cells
// h - p, h in actions; for NE: (-1,-1), (-1,0), (0,-1), (-2,-1), (-1,-2).
TEST(OptimumTest, SimultaneousOneStepStartsAreActionMinusPrey) {
  const HuntingDynamics dyn(CatchRule::kSimultaneous);
  const std::vector<int> ne = MinStepsToCatch(dyn, 0);
  for (int cell : {CellIndex(-1, -1), CellIndex(-1, 0), CellIndex(0, -1), CellIndex(-2, -1),
                   CellIndex(-1, -2)}) {
    EXPECT_EQ(ne[cell], 1) << cell;
  }
  for (int p = 0; p < kNumPreyKinds; ++p) {
    const std::vector<int> steps = MinStepsToCatch(dyn, p);
    for (int s = 1; s < kCells; ++s) {
      bool one_step = false;
      for (const Move& h : kActions) {
        one_step |= s == CellIndex(h.dx - kPreyMoves[p].dx, h.dy - kPreyMoves[p].dy);
      }
      EXPECT_EQ(steps[s] == 1, one_step) << "p=" << p << " s=" << s;
    }
  }
}

// The prey kinds are mirror images of each other, so the optima agree; more
// strongly, min_steps of prey NW at (dx, dy) equals that of NE at (-dx, dy).
TEST(OptimumTest, PreyKindsAreMirrorImages) {
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    const std::vector<int> ne = MinStepsToCatch(dyn, 0);
    const std::vector<int> nw = MinStepsToCatch(dyn, 1);
    const std::vector<int> se = MinStepsToCatch(dyn, 2);
    const std::vector<int> sw = MinStepsToCatch(dyn, 3);
    for (int s = 0; s < kCells; ++s) {
      if (dyn.IsCaught(s)) continue;
      const int x = CellX(s), y = CellY(s);
      EXPECT_EQ(nw[CellIndex(-x, y)], ne[s]) << RuleName(rule) << " s=" << s;
      EXPECT_EQ(se[CellIndex(x, -y)], ne[s]) << RuleName(rule) << " s=" << s;
      EXPECT_EQ(sw[CellIndex(-x, -y)], ne[s]) << RuleName(rule) << " s=" << s;
    }
  }
}

// MinStepsToCatch equals an exhaustive search over all action sequences up to
// depth kSearchDepth on the independent model, for every rule, kind and state.
TEST(OptimumTest, MinStepsMatchesBruteForceSearch) {
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    for (int p = 0; p < kNumPreyKinds; ++p) {
      const std::vector<int> steps = MinStepsToCatch(dyn, p);
      ASSERT_EQ(static_cast<int>(steps.size()), dyn.num_states());
      EXPECT_EQ(steps[dyn.caught_state()], 0);
      int sum = 0;
      for (int s = 0; s < kCells; ++s) {
        if (dyn.IsCaught(s)) continue;
        const int want = BruteForceMinSteps(rule, CellX(s), CellY(s), p);
        ASSERT_GT(want, 0) << RuleName(rule) << " s=" << s << ": nothing within depth 7";
        EXPECT_EQ(steps[s], want) << RuleName(rule) << " p=" << kPreyNames[p] << " s=" << s;
        if (s != 0) sum += want;
      }
      // The optimum's numerators (SPEC 1), recomputed from the brute force.
      const int numerator = rule == CatchRule::kSimultaneous  ? 146
                            : rule == CatchRule::kHunterFirst ? 150
                                                              : 130;
      EXPECT_EQ(sum, numerator) << RuleName(rule) << " p=" << kPreyNames[p];
    }
  }
}

// SPEC 1: with gamma = 0.9 and +10/-1 the discounted-optimal policy takes
// exactly the minimal number of steps. The optimal value of a state m steps
// from the catch is V_m = -(1 - gamma^(m-1)) / (1 - gamma) + 10 gamma^(m-1),
// strictly decreasing in m, so value iteration must reproduce V_{min_steps}.
TEST(OptimumTest, DiscountedOptimalValueTakesMinimalSteps) {
  constexpr double kGamma = 0.9;
  for (CatchRule rule : kAllCatchRules) {
    const HuntingDynamics dyn(rule);
    for (int p = 0; p < kNumPreyKinds; ++p) {
      const std::vector<int> steps = MinStepsToCatch(dyn, p);
      std::vector<double> v(dyn.num_states(), 0.0);
      for (double change = 1; change > kValueTol * 1e-2;) {
        change = 0;
        for (int s = 0; s < dyn.num_states(); ++s) {
          if (dyn.IsCaught(s)) continue;
          double best = -1e300;
          for (int a = 0; a < kNumActions; ++a) {
            const HuntingDynamics::Outcome o = dyn.Next(s, a, p);
            const double q = o.caught ? 10.0 : -1.0 + kGamma * v[o.next_state];
            best = q > best ? q : best;
          }
          change = std::max(change, std::abs(best - v[s]));
          v[s] = best;
        }
      }
      for (int s = 0; s < dyn.num_states(); ++s) {
        if (dyn.IsCaught(s)) continue;
        const int m = steps[s];
        const double vm =
            -(1 - std::pow(kGamma, m - 1)) / (1 - kGamma) + 10 * std::pow(kGamma, m - 1);
        EXPECT_NEAR(v[s], vm, kValueTol) << RuleName(rule) << " s=" << s << " m=" << m;
        // Every greedy action moves one step closer to the catch.
        for (int a = 0; a < kNumActions; ++a) {
          const HuntingDynamics::Outcome o = dyn.Next(s, a, p);
          const double q = o.caught ? 10.0 : -1.0 + kGamma * v[o.next_state];
          if (q > v[s] - kValueTol) {
            EXPECT_EQ(o.caught ? 1 : 1 + steps[o.next_state], m) << RuleName(rule) << " s=" << s;
          }
        }
      }
    }
  }
}

// Under HUNTER_FIRST the coincident cell 0 is live and one `stay` from a catch.
TEST(OptimumTest, HunterFirstCoincidentCellIsOneStep) {
  const HuntingDynamics dyn(CatchRule::kHunterFirst);
  for (int p = 0; p < kNumPreyKinds; ++p) {
    const std::vector<int> steps = MinStepsToCatch(dyn, p);
    ASSERT_EQ(steps.size(), 50u);
    EXPECT_EQ(steps[0], 1);
    EXPECT_EQ(steps[49], 0);
  }
}

}  // namespace
}  // namespace mmrl::hunting
