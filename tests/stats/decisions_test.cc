#include "stats/decisions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "stats/paired.h"
#include "tests/stats/sim.h"

namespace mmrl::stats {
namespace {

using testing::kAlpha;
constexpr double kInf = std::numeric_limits<double>::infinity();

Claim RateAtLeast(double p0) {
  return {.relation = Relation::kAtLeast, .method = Method::kRate, .threshold = p0};
}

TEST(ClaimValidationTest, RefusesBadClaimsNamingTheField) {
  auto bad = [](Claim c, const char* field) {
    const absl::Status s = ValidateClaim(c);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << field;
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
    EXPECT_FALSE(ClaimTracker::Create(c).ok());
  };
  Claim c = RateAtLeast(0.7);
  EXPECT_TRUE(ValidateClaim(c).ok());
  c.alpha = 0;
  bad(c, "alpha");
  c.alpha = 1.5;
  bad(c, "alpha");
  bad({.relation = Relation::kNotWorse, .method = Method::kMeanDifference, .margin = -0.1},
      "margin");
  bad({.relation = Relation::kEquivalent, .method = Method::kMeanDifference, .margin = 0},
      "margin");
  bad({.relation = Relation::kNotWorse, .method = Method::kSign, .margin = 0.1}, "mean_difference");
  bad({.relation = Relation::kBetter, .method = Method::kRate}, "two arms");
  bad({.relation = Relation::kAtLeast, .method = Method::kSign}, "one arm");
  bad({.relation = Relation::kAtMost, .method = Method::kBettingMean, .lo = 1, .hi = 1}, "lo");
  bad({.relation = Relation::kAtMost, .method = Method::kRate, .threshold = NAN}, "threshold");
  bad({.relation = Relation::kAtLeast, .method = Method::kRate, .threshold = 1.2}, "threshold");
  bad({.relation = Relation::kAtLeast,
       .method = Method::kBettingMean,
       .threshold = 0.5,
       .grid = kMaxGrid + 1},
      "grid");
  bad({.relation = Relation::kAtLeast,
       .method = Method::kBettingMean,
       .threshold = -1,
       .lo = 0,
       .hi = 5},
      "threshold");
}

TEST(ClaimTrackerTest, RefusesBadValuesAndAddsNothing) {
  auto rate = ClaimTracker::Create(RateAtLeast(0.7));
  ASSERT_TRUE(rate.ok());
  EXPECT_EQ(rate->Add(0.5).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(rate->AddPair(1, 0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(rate->Evaluate().seeds, 0);
  auto mean = ClaimTracker::Create(
      {.relation = Relation::kAtMost, .method = Method::kBettingMean, .threshold = 3, .hi = 5});
  ASSERT_TRUE(mean.ok());
  EXPECT_EQ(mean->Add(5.5).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(mean->Add(NAN).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(mean->Add(2).ok());
  EXPECT_EQ(mean->Evaluate().seeds, 1);
  auto sign = ClaimTracker::Create({.relation = Relation::kBetter, .method = Method::kSign});
  ASSERT_TRUE(sign.ok());
  EXPECT_EQ(sign->AddPair(NAN, 1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(sign->Add(1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(sign->Evaluate().seeds, 0);
  const double a[] = {1, 2}, b[] = {1};
  EXPECT_EQ(
      EvaluateClaim({.relation = Relation::kBetter, .method = Method::kSign}, a, b).status().code(),
      absl::StatusCode::kInvalidArgument);
}

TEST(SignCsTest, DropsTiesAndOrdersCensoredRunsLast) {
  // Trials to criterion: lower is better; +inf = never learned.
  SignCs sign(kAlpha, /*higher_is_better=*/false);
  sign.AddPair(10, 20);      // A better
  sign.AddPair(kInf, 30);    // A never learned: worse
  sign.AddPair(kInf, kInf);  // both never: tie
  sign.AddPair(7, 7);        // tie
  sign.AddPair(5, kInf);     // A better
  EXPECT_EQ(sign.pairs(), 5);
  EXPECT_EQ(sign.ties(), 2);
  EXPECT_EQ(sign.wins(), 2);
  EXPECT_EQ(sign.cs().n(), 3);
}

// Coverage of the paired parameters away from A = B: A succeeds with 0.8, B
// with 0.5, independently given the seed, so the mean difference is 0.3 and
// q = P(A better | no tie) = 0.4 / (0.4 + 0.1) = 0.8. Checked at every n.
TEST(PairedTest, CoverTheTrueDifferenceAndSignProbabilityAtEveryN) {
  int mean_covered = 0, sign_covered = 0;
  for (int stream = 0; stream < testing::kStreams; ++stream) {
    Rng rng = testing::StreamRng(6, 0, stream);
    PairedMeanCs mean({.lo = 0, .hi = 1, .alpha = kAlpha}, /*higher_is_better=*/true);
    SignCs sign(kAlpha, /*higher_is_better=*/true);
    bool mean_ok = true, sign_ok = true;
    for (int n = 0; n < testing::kStreamLength && (mean_ok || sign_ok); ++n) {
      const double a = testing::Bernoulli(rng, 0.8), b = testing::Bernoulli(rng, 0.5);
      mean.AddPair(a, b);
      sign.AddPair(a, b);
      mean_ok = mean_ok && mean.cs().interval().Contains(0.3);
      sign_ok = sign_ok && sign.cs().interval().Contains(0.8);
    }
    mean_covered += mean_ok;
    sign_covered += sign_ok;
  }
  const double mean_coverage = static_cast<double>(mean_covered) / testing::kStreams;
  const double sign_coverage = static_cast<double>(sign_covered) / testing::kStreams;
  std::printf(
      "[ calibration ] paired mean difference (0.3, successes): coverage %.4f over %d "
      "streams\n",
      mean_coverage, testing::kStreams);
  std::printf("[ calibration ] sign CS on q = 0.8 (ties dropped): coverage %.4f over %d streams\n",
              sign_coverage, testing::kStreams);
  EXPECT_GE(mean_coverage, 1 - kAlpha);
  EXPECT_GE(sign_coverage, 1 - kAlpha);
}

// The verdicts on clear cases, and "did not hold" only once the interval
// excludes the claim, never for lack of data.
TEST(ClaimTrackerTest, VerdictsFollowTheInterval) {
  auto tracker = ClaimTracker::Create(RateAtLeast(0.7));
  ASSERT_TRUE(tracker.ok());
  Evaluation e = tracker->Evaluate();
  EXPECT_EQ(e.verdict, Verdict::kUndecided);
  EXPECT_EQ(e.interval.lo, 0);
  EXPECT_EQ(e.interval.hi, 1);
  // Two failures: far from enough to say the rate is below 0.7.
  ASSERT_TRUE(tracker->Add(0).ok());
  ASSERT_TRUE(tracker->Add(0).ok());
  EXPECT_EQ(tracker->Evaluate().verdict, Verdict::kUndecided);
  // Only failures: eventually the interval lies below 0.7.
  int n = 2;
  while (tracker->Evaluate().verdict == Verdict::kUndecided && n < 100) {
    ASSERT_TRUE(tracker->Add(0).ok());
    ++n;
  }
  e = tracker->Evaluate();
  EXPECT_EQ(e.verdict, Verdict::kDidNotHold);
  EXPECT_LT(e.interval.hi, 0.7);
  EXPECT_LE(e.p_not_held, kAlpha);
  EXPECT_LT(n, 10);
  // All successes: held, with the interval above 0.7.
  std::vector<double> ones(40, 1.0);
  absl::StatusOr<Evaluation> held = EvaluateClaim(RateAtLeast(0.7), ones);
  ASSERT_TRUE(held.ok());
  EXPECT_EQ(held->verdict, Verdict::kHeld);
  EXPECT_GE(held->interval.lo, 0.7);
  EXPECT_EQ(held->used, 40);
}

TEST(ClaimTrackerTest, BatchEqualsIncremental) {
  Rng rng(3);
  std::vector<double> a, b;
  for (int i = 0; i < 200; ++i) {  // paired by a shared seed effect; mean difference 0.1
    const double seed_effect = testing::Beta(rng, 2, 2);
    a.push_back(0.5 * seed_effect + 0.5 * testing::Beta(rng, 3, 2));
    b.push_back(0.5 * seed_effect + 0.5 * testing::Beta(rng, 2, 3));
  }
  const Claim claim{
      .relation = Relation::kNotWorse, .method = Method::kMeanDifference, .margin = 0.05};
  absl::StatusOr<Evaluation> batch = EvaluateClaim(claim, a, b);
  ASSERT_TRUE(batch.ok());
  auto tracker = ClaimTracker::Create(claim);
  ASSERT_TRUE(tracker.ok());
  for (size_t start = 0; start < a.size(); start += 25) {  // batches of 25 seeds
    for (size_t i = start; i < std::min(a.size(), start + 25); ++i) {
      ASSERT_TRUE(tracker->AddPair(a[i], b[i]).ok());
    }
    (void)tracker->Evaluate();
  }
  const Evaluation inc = tracker->Evaluate();
  EXPECT_EQ(inc.verdict, batch->verdict);
  EXPECT_EQ(inc.interval.lo, batch->interval.lo);
  EXPECT_EQ(inc.interval.hi, batch->interval.hi);
  EXPECT_EQ(inc.p_held, batch->p_held);
  EXPECT_EQ(batch->verdict, Verdict::kHeld);  // mean difference 0.1 > -0.05
}

TEST(HolmTest, StepDown) {
  const double p[] = {0.01, 0.04, 0.03, 0.005};
  // Sorted: 0.005 <= 0.05/4, 0.01 <= 0.05/3, 0.03 > 0.05/2: stop.
  EXPECT_EQ(HolmRejections(p, 0.05), (std::vector<bool>{true, false, false, true}));
  const double all[] = {0.01, 0.02, 0.04};
  EXPECT_EQ(HolmRejections(all, 0.05), (std::vector<bool>{true, true, true}));
  EXPECT_TRUE(HolmRejections({}, 0.05).empty());
}

TEST(FamilyVerdictsTest, OneClaimIsItsOwnVerdictAndMoreClaimsAreStricter) {
  Evaluation held{.p_held = 0.03, .p_not_held = 1};
  Evaluation not_held{.p_held = 1, .p_not_held = 0.001};
  Evaluation open{.p_held = 0.5, .p_not_held = 0.5};
  EXPECT_EQ(FamilyVerdicts(std::vector{held}, 0.05), std::vector{Verdict::kHeld});
  // 0.03 > 0.05 / 2: with a second open claim the first is no longer held.
  EXPECT_EQ(FamilyVerdicts(std::vector{held, open}, 0.05),
            (std::vector{Verdict::kUndecided, Verdict::kUndecided}));
  EXPECT_EQ(FamilyVerdicts(std::vector{held, not_held, open}, 0.05),
            (std::vector{Verdict::kUndecided, Verdict::kDidNotHold, Verdict::kUndecided}));
}

// One seed's pair of A-versus-A values: a seed effect shared by both arms
// (common random numbers) plus each arm's own noise, the same for A and B.
void BoundedPair(Rng& rng, double* a, double* b) {
  const double seed_effect = testing::Beta(rng, 2, 2);
  *a = 0.5 * seed_effect + 0.5 * testing::Beta(rng, 2, 3);
  *b = 0.5 * seed_effect + 0.5 * testing::Beta(rng, 2, 3);
}
// Successes (0/1) of two equal arms, independent given the seed: the
// hardest case for a mean difference (all mass at -1, 0, 1).
void SuccessPair(Rng& rng, double* a, double* b) {
  *a = testing::Bernoulli(rng, 0.5);
  *b = testing::Bernoulli(rng, 0.5);
}
// Trials to criterion: a seed's difficulty shared by both arms, geometric
// learning times, censored (+inf: never learned) beyond 60 trials; many ties.
void TrialsToCriterionPair(Rng& rng, double* a, double* b) {
  const double rate = 0.02 + 0.08 * rng.Uniform();
  const auto draw = [&] {
    const double trials = std::floor(-std::log(1 - rng.Uniform()) / rate) + 1;
    return trials > 60 ? kInf : trials;
  };
  *a = draw();
  *b = draw();
}

// Issue 12: the false-decision rate of an A-versus-A claim is <= alpha,
// checked after every seed up to n = 200, over 2000 simulated sweeps: A and B
// are the same arm, so "A better than B" is false and "A equivalent to B" /
// "A not worse" are true; a sweep counts once if the wrong verdict is ever
// reached.
TEST(ClaimTrackerTest, AVersusAFalseDecisionRateIsAtMostAlpha) {
  struct ACase {
    const char* name;
    Claim claim;
    Verdict wrong;
    void (*draw)(Rng&, double*, double*);
  };
  const ACase cases[] = {
      {"sign: A better than B",
       {.relation = Relation::kBetter, .method = Method::kSign},
       Verdict::kHeld,
       BoundedPair},
      {"sign, trials to criterion (censored): A learns first",
       {.relation = Relation::kBetter, .method = Method::kSign, .higher_is_better = false},
       Verdict::kHeld,
       TrialsToCriterionPair},
      {"mean difference: A better than B",
       {.relation = Relation::kBetter, .method = Method::kMeanDifference},
       Verdict::kHeld,
       BoundedPair},
      {"mean difference, successes 0/1: A better than B",
       {.relation = Relation::kBetter, .method = Method::kMeanDifference},
       Verdict::kHeld,
       SuccessPair},
      {"mean difference: A not worse by 0.05",
       {.relation = Relation::kNotWorse, .method = Method::kMeanDifference, .margin = 0.05},
       Verdict::kDidNotHold,
       BoundedPair},
      {"mean difference: A equivalent within 0.05",
       {.relation = Relation::kEquivalent, .method = Method::kMeanDifference, .margin = 0.05},
       Verdict::kDidNotHold,
       BoundedPair},
  };
  for (int k = 0; k < 6; ++k) {
    const ACase& c = cases[k];
    int wrong = 0;
    for (int stream = 0; stream < testing::kStreams; ++stream) {
      Rng rng = testing::StreamRng(4, k, stream);
      auto tracker = ClaimTracker::Create(c.claim);
      ASSERT_TRUE(tracker.ok());
      for (int n = 0; n < testing::kStreamLength; ++n) {
        double a = 0, b = 0;
        c.draw(rng, &a, &b);
        ASSERT_TRUE(tracker->AddPair(a, b).ok());
        if (tracker->Evaluate().verdict == c.wrong) {
          ++wrong;
          break;
        }
      }
    }
    const double rate = static_cast<double>(wrong) / testing::kStreams;
    std::printf("[ calibration ] A versus A, %s: false-decision rate %.4f over %d sweeps\n", c.name,
                rate, testing::kStreams);
    EXPECT_LE(rate, kAlpha) << c.name;
  }
}

// Family-wise: three A-versus-A claims decided together with Holm; a sweep
// counts as a false decision if any claim is ever falsely held.
TEST(FamilyVerdictsTest, AVersusAFamilyWiseFalseHeldRateIsAtMostAlpha) {
  int wrong = 0;
  for (int stream = 0; stream < testing::kStreams; ++stream) {
    Rng rng = testing::StreamRng(5, 0, stream);
    std::vector<ClaimTracker> trackers;
    for (int k = 0; k < 3; ++k) {
      trackers.push_back(
          *ClaimTracker::Create({.relation = Relation::kBetter, .method = Method::kSign}));
    }
    bool any = false;
    std::vector<Evaluation> evaluations(trackers.size());
    for (int n = 0; n < testing::kStreamLength && !any; ++n) {
      double min_p = 1;
      for (size_t k = 0; k < trackers.size(); ++k) {
        const double a = testing::Bernoulli(rng, 0.6), b = testing::Bernoulli(rng, 0.6);
        ASSERT_TRUE(trackers[k].AddPair(a, b).ok());
        evaluations[k] = trackers[k].Evaluate();
        min_p = std::min(min_p, evaluations[k].p_held);
      }
      // Holm rejects nothing unless the smallest p-value is <= alpha / k.
      if (min_p > kAlpha / static_cast<double>(trackers.size())) continue;
      for (Verdict v : FamilyVerdicts(evaluations, kAlpha)) any = any || v == Verdict::kHeld;
    }
    wrong += any;
  }
  const double rate = static_cast<double>(wrong) / testing::kStreams;
  std::printf(
      "[ calibration ] A versus A, 3 sign claims under Holm: family-wise false-held "
      "rate %.4f over %d sweeps\n",
      rate, testing::kStreams);
  EXPECT_LE(rate, kAlpha);
}

// Power, on fixed streams: clear claims get decided, and in the right direction.
TEST(ClaimTrackerTest, ClearClaimsAreDecidedTheRightWay) {
  auto seeds_to_decision = [](const Claim& claim, double p, uint64_t seed) {
    auto tracker = ClaimTracker::Create(claim);
    Rng rng(seed);
    for (int n = 1; n <= 500; ++n) {
      EXPECT_TRUE(tracker->Add(testing::Bernoulli(rng, p)).ok());
      const Verdict v = tracker->Evaluate().verdict;
      if (v != Verdict::kUndecided) return std::pair{v, n};
    }
    return std::pair{Verdict::kUndecided, 500};
  };
  const auto [v1, n1] = seeds_to_decision(RateAtLeast(0.7), 0.95, 1);
  EXPECT_EQ(v1, Verdict::kHeld);
  const auto [v2, n2] = seeds_to_decision(RateAtLeast(0.95), 0.7, 1);
  EXPECT_EQ(v2, Verdict::kDidNotHold);
  EXPECT_LT(n1, 200);
  EXPECT_LT(n2, 200);
}

// "A not better than B" is "A better than B" with held and did not hold
// exchanged: with the symmetric (Jeffreys) prior on q its p-values are those of
// "B better than A", since swapping the arms maps q to 1 - q.
TEST(NotBetterTest, IsBetterWithTheArmsSwapped) {
  const std::vector<double> a = {1, 5, 2, 8, 3, 9, 4, 4, 7, 6, 2, 3};
  const std::vector<double> b = {2, 4, 3, 1, 6, 2, 5, 4, 3, 8, 1, 9};  // one tie (seed 8)
  for (bool higher : {true, false}) {
    const Claim nb = {
        .relation = Relation::kNotBetter, .method = Method::kSign, .higher_is_better = higher};
    const Claim better = {
        .relation = Relation::kBetter, .method = Method::kSign, .higher_is_better = higher};
    absl::StatusOr<Evaluation> x = EvaluateClaim(nb, a, b);
    absl::StatusOr<Evaluation> y = EvaluateClaim(better, b, a);
    ASSERT_TRUE(x.ok() && y.ok());
    EXPECT_NEAR(x->p_held, y->p_held, 1e-12);
    EXPECT_NEAR(x->p_not_held, y->p_not_held, 1e-12);
    EXPECT_EQ(x->verdict, y->verdict);
    EXPECT_EQ(x->used, 11);  // the tie is dropped
    // And the complement of BETTER on the same arms.
    absl::StatusOr<Evaluation> z = EvaluateClaim(better, a, b);
    ASSERT_TRUE(z.ok());
    EXPECT_DOUBLE_EQ(x->p_held, z->p_not_held);
    EXPECT_DOUBLE_EQ(x->p_not_held, z->p_held);
  }
}

TEST(NotBetterTest, DidNotHoldWhenTheSeedsShowABetterHeldWhenTheyShowBAtLeastAsGood) {
  const Claim nb = {.relation = Relation::kNotBetter, .method = Method::kSign};
  std::vector<double> a(20, 2), b(20, 1);  // A higher (better) in every seed
  absl::StatusOr<Evaluation> e = EvaluateClaim(nb, a, b);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->verdict, Verdict::kDidNotHold);
  EXPECT_GT(e->interval.lo, 0.5);
  e = EvaluateClaim(nb, b, a);  // B better in every seed
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->verdict, Verdict::kHeld);
  EXPECT_LT(e->interval.hi, 0.5);
  // One pair decides nothing: never "held" from lack of evidence.
  e = EvaluateClaim(nb, std::vector<double>{1}, std::vector<double>{2});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->verdict, Verdict::kUndecided);
  // As a mean difference too.
  const Claim md = {
      .relation = Relation::kNotBetter, .method = Method::kMeanDifference, .lo = 1, .hi = 2};
  EXPECT_TRUE(ValidateClaim(md).ok());
  e = EvaluateClaim(md, a, b);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->verdict, Verdict::kDidNotHold);
  // A one-arm method is refused.
  EXPECT_FALSE(ValidateClaim({.relation = Relation::kNotBetter, .method = Method::kRate}).ok());
}

}  // namespace
}  // namespace mmrl::stats
