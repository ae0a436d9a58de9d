// Deciding a stated claim with anytime-valid statistics: the verdict stays
// valid however often it is looked at and whenever seeds stop, so a scheduler
// may add seeds until the claim is decided without the optional-stopping bias
// of "run more seeds until p < 0.05".
//
// A claim is a relation on one parameter (a rate, a mean, P(A better than B),
// a mean difference), decided by that parameter's confidence sequence (CS) at
// the claim's alpha:
//   held          the CS lies inside the claim's region;
//   did not hold  the CS lies outside it (only then: never from lack of data);
//   undecided     the CS still straddles its boundary (reported with the CS).
// A wrong verdict (held when the claim is false, or did not hold when it is
// true) needs the CS to miss the true parameter, so for one claim
// P(ever a wrong verdict) <= alpha, at every number of seeds at once.
//
// Each evaluation also carries two anytime-valid p-values from the same
// e-processes as the CS (Ramdas, Grunwald, Vovk & Shafer 2023): p_held against
// "the claim is false" and p_not_held against "the claim is true"; the
// claim's own verdict is p_held <= alpha / p_not_held <= alpha. Across the k
// claims of a sweep, FamilyVerdicts applies Holm's step-down (Holm 1979, Scand. J. Statist. 6(2))
// to each kind of p-value at the family alpha: Holm is valid for arbitrarily dependent p-values,
// and an anytime-valid p-value is a valid p-value at any stopping time, so P(some claim falsely
// held, at any time) <= family alpha, and likewise for "did not hold": each kind separately, so
// both together at most 2 x family alpha in the worst case (for a single claim both kinds come from
// one e-process and together stay <= alpha). (Vovk & Wang 2021 give the e-value alternatives, e.g.
// averaging e-values; Holm on p = 1/e is used here.)
//
// The verdicts come from the exact p-values; a betting method's reported
// interval is rounded outward to its grid (at most one step per side, see
// betting_cs.h), so at the moment of a verdict it may still touch the claim's
// boundary by that much. The numbers come from the C library's log, exp and
// lgamma: identical for identical inputs on one machine and libm, not
// guaranteed bit for bit across libm versions.
//
// Batch (a report: every seed at once, in seed order) and incremental (a
// scheduler: batches of seeds) use the same ClaimTracker: Add the seeds in
// seed order, Evaluate() whenever needed; EvaluateClaim does the batch in one
// call. The result depends only on the values in seed order.
//
// Thread safety: ClaimTracker is a value; Evaluate from several threads, Add
// from one. The free functions are pure.
#pragma once

#include <cstdint>
#include <span>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "stats/bernoulli_cs.h"
#include "stats/betting_cs.h"
#include "stats/empirical_bernstein_cs.h"
#include "stats/interval.h"
#include "stats/paired.h"

namespace mmrl::stats {

// What the claim says about its parameter theta.
enum class Relation {
  kAtLeast,     // one arm: theta >= threshold (a rate >= p0, a mean >= c)
  kAtMost,      // one arm: theta <= threshold
  kBetter,      // two arms: A better than B (kSign: q > 1/2; kMeanDifference: d > 0)
  kNotWorse,    // two arms, non-inferiority: d > -margin (kMeanDifference)
  kEquivalent,  // two arms, equivalence: -margin < d < margin (kMeanDifference)
  // Two arms: A is not better than B (kSign: q <= 1/2; kMeanDifference:
  // d <= 0), the complement of kBetter: held when the CS shows B at least as
  // good, did not hold when it shows A better. The anytime-valid reading of
  // "A is not significantly better than B": a fixed-sample test's "p >= 0.05"
  // is absence of evidence and never decides, whereas this needs evidence
  // either way (Howard, Ramdas, McAuliffe & Sekhon 2021, Ann. Statist. 49(2):
  // a CS decides any one-sided hypothesis on its parameter at every time).
  kNotBetter,
};

// The parameter and its confidence sequence.
enum class Method {
  kRate,                    // one arm, values 0/1: Robbins's mixture (bernoulli_cs.h)
  kBettingMean,             // one arm, values in [lo, hi]: betting (betting_cs.h)
  kEmpiricalBernsteinMean,  // one arm, values in [lo, hi]: (empirical_bernstein_cs.h)
  kSign,                    // two arms paired by seed: q = P(A better | no tie) (paired.h)
  kMeanDifference,          // two arms paired by seed: mean of A - B by betting (paired.h)
};

inline constexpr int kMaxGrid = 100000;

struct Claim {
  Relation relation = Relation::kAtLeast;
  Method method = Method::kRate;
  double threshold = 0;  // kAtLeast, kAtMost: p0 or c, in the statistic's units
  double margin = 0;     // kNotWorse, kEquivalent: > 0, in the statistic's units
  // The statistic's bounds (kBettingMean, kEmpiricalBernsteinMean,
  // kMeanDifference); a rate is always in [0, 1].
  double lo = 0;
  double hi = 1;
  bool higher_is_better = true;  // two-arm relations: which way is "better"
  double alpha = 0.05;           // 0 < alpha < 1
  // Betting methods: BettingCsOptions::grid, 2..kMaxGrid (memory and time
  // per seed grow with it: 32 bytes and ~1 ns per grid point).
  int grid = 1000;
};

// INVALID_ARGUMENT naming the field: alpha outside (0, 1), lo >= hi, a
// margin <= 0 for kNotWorse / kEquivalent, a one-arm relation with a two-arm
// method or the reverse, a margin relation with kSign, a threshold outside
// the statistic's range ([0, 1] for a rate, [lo, hi] for a mean).
absl::Status ValidateClaim(const Claim& claim);

enum class Verdict { kHeld, kDidNotHold, kUndecided };
const char* VerdictName(Verdict verdict);  // "held", "did not hold", "undecided"

struct Evaluation {
  Verdict verdict = Verdict::kUndecided;
  // The CS of the parameter at the claim's alpha (running intersection): a
  // rate, a mean, q, or a mean difference oriented so that "better" is > 0.
  Interval interval = {};
  int64_t seeds = 0;      // seeds (pairs) added
  int64_t used = 0;       // of them in the CS: kSign drops ties
  double p_held = 1;      // anytime-valid, against "the claim is false"
  double p_not_held = 1;  // anytime-valid, against "the claim is true"
  // Both p-values <= alpha: the CS emptied (data that contradict the model,
  // e.g. a drifting rate; probability <= alpha under it). Verdict undecided.
  bool contradictory = false;
};

class ClaimTracker {
 public:
  // The claim must pass ValidateClaim.
  static absl::StatusOr<ClaimTracker> Create(const Claim& claim);

  // One seed of a one-arm claim: 0 or 1 for kRate, a value in [lo, hi]
  // otherwise. INVALID_ARGUMENT (nothing added) for anything else.
  absl::Status Add(double value);
  // One seed of a two-arm claim: (A_s, B_s). kSign takes any non-NaN values
  // (+inf: never reached the criterion); kMeanDifference values in [lo, hi].
  absl::Status AddPair(double a, double b);

  Evaluation Evaluate() const;
  const Claim& claim() const { return claim_; }

 private:
  ClaimTracker(const Claim& claim,
               std::variant<BernoulliCs, BettingCs, EmpiricalBernsteinCs, SignCs, PairedMeanCs> cs);

  Claim claim_;
  int64_t seeds_ = 0;
  std::variant<BernoulliCs, BettingCs, EmpiricalBernsteinCs, SignCs, PairedMeanCs> cs_;
};

// The batch form: a (and b for two-arm claims, same length) in seed order.
absl::StatusOr<Evaluation> EvaluateClaim(const Claim& claim, std::span<const double> a,
                                         std::span<const double> b = {});

// Holm's step-down at level alpha over p-values: rejected[i] is true when
// hypothesis i is rejected. Sorts the p-values ascending and rejects while
// p_(j) <= alpha / (k - j) (j = 0, 1, ...). Controls the family-wise error at
// alpha for any dependence between the p-values.
std::vector<bool> HolmRejections(std::span<const double> p_values, double alpha);

// Verdicts for k claims under family-wise control at `family_alpha`: held
// where Holm rejects on the p_held values, did not hold where Holm rejects on
// the p_not_held values, undecided otherwise (and where both, or the
// evaluation is contradictory). For k = 1 and family_alpha = the claim's
// alpha this is the claim's own verdict.
std::vector<Verdict> FamilyVerdicts(std::span<const Evaluation> evaluations, double family_alpha);

}  // namespace mmrl::stats
