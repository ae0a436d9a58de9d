#include "stats/decisions.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <type_traits>
#include <utility>

#include "absl/strings/str_cat.h"

namespace mmrl::stats {
namespace {

bool TwoArm(Method m) { return m == Method::kSign || m == Method::kMeanDifference; }
bool OneArm(Relation r) { return r == Relation::kAtLeast || r == Relation::kAtMost; }
bool HasMargin(Relation r) { return r == Relation::kNotWorse || r == Relation::kEquivalent; }

// The thresholds of the claim's region on its parameter (the values whose
// p-values the verdict needs).
std::vector<double> Thresholds(const Claim& c) {
  switch (c.relation) {
    case Relation::kAtLeast:
    case Relation::kAtMost:
      return {c.threshold};
    case Relation::kBetter:
    case Relation::kNotBetter:
      return {c.method == Method::kSign ? 0.5 : 0.0};
    case Relation::kNotWorse:
      return {-c.margin};
    case Relation::kEquivalent:
      return {-c.margin, c.margin};
  }
  return {};
}

}  // namespace

absl::Status ValidateClaim(const Claim& c) {
  if (!(c.alpha > 0 && c.alpha < 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("claim: alpha = ", c.alpha, " is outside (0, 1); use e.g. 0.05"));
  }
  if (c.method != Method::kRate && c.method != Method::kSign) {
    if (!std::isfinite(c.lo) || !std::isfinite(c.hi) || !(c.lo < c.hi)) {
      return absl::InvalidArgumentError(absl::StrCat("claim: the statistic's bounds lo = ", c.lo,
                                                     ", hi = ", c.hi,
                                                     " must be finite with lo < hi"));
    }
    if (c.grid < 2 || c.grid > kMaxGrid) {
      return absl::InvalidArgumentError(absl::StrCat("claim: grid = ", c.grid, " must be in [2, ",
                                                     kMaxGrid,
                                                     "] (the default 1000 resolves 0.1% of "
                                                     "the statistic's range)"));
    }
  }
  if (OneArm(c.relation) == TwoArm(c.method)) {
    return absl::InvalidArgumentError(
        OneArm(c.relation)
            ? "claim: relation at_least / at_most compares one arm with a threshold; its method "
              "must be rate, betting_mean or empirical_bernstein_mean"
            : "claim: relation better / not_worse / equivalent compares two arms; its method must "
              "be sign or mean_difference");
  }
  if (OneArm(c.relation)) {
    const double lo = c.method == Method::kRate ? 0.0 : c.lo;
    const double hi = c.method == Method::kRate ? 1.0 : c.hi;
    if (!(c.threshold >= lo && c.threshold <= hi)) {
      return absl::InvalidArgumentError(
          absl::StrCat("claim: threshold = ", c.threshold, " is outside the statistic's range [",
                       lo, ", ", hi, "]: such a claim is decided before any seed"));
    }
  }
  if (HasMargin(c.relation)) {
    if (c.method != Method::kMeanDifference) {
      return absl::InvalidArgumentError(
          "claim: a margin (not_worse, equivalent) is in the statistic's units: its method must "
          "be mean_difference, not sign");
    }
    if (!(c.margin > 0) || !std::isfinite(c.margin)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "claim: margin = ", c.margin, " must be > 0 (the allowed shortfall or difference)"));
    }
  }
  return absl::OkStatus();
}

const char* VerdictName(Verdict verdict) {
  switch (verdict) {
    case Verdict::kHeld:
      return "held";
    case Verdict::kDidNotHold:
      return "did not hold";
    case Verdict::kUndecided:
      return "undecided";
  }
  return "?";
}

ClaimTracker::ClaimTracker(
    const Claim& claim,
    std::variant<BernoulliCs, BettingCs, EmpiricalBernsteinCs, SignCs, PairedMeanCs> cs)
    : claim_(claim), cs_(std::move(cs)) {}

absl::StatusOr<ClaimTracker> ClaimTracker::Create(const Claim& c) {
  if (absl::Status s = ValidateClaim(c); !s.ok()) return s;
  std::vector<double> thresholds = Thresholds(c);
  BettingCsOptions betting{
      .lo = c.lo, .hi = c.hi, .alpha = c.alpha, .grid = c.grid, .thresholds = thresholds};
  switch (c.method) {
    case Method::kRate:
      return ClaimTracker(c, BernoulliCs(c.alpha, thresholds));
    case Method::kBettingMean:
      return ClaimTracker(c, BettingCs(betting));
    case Method::kEmpiricalBernsteinMean:
      return ClaimTracker(
          c, EmpiricalBernsteinCs(
                 {.lo = c.lo, .hi = c.hi, .alpha = c.alpha, .thresholds = thresholds}));
    case Method::kSign:
      return ClaimTracker(c, SignCs(c.alpha, c.higher_is_better, thresholds));
    case Method::kMeanDifference:
      return ClaimTracker(c, PairedMeanCs(betting, c.higher_is_better));
  }
  return absl::InvalidArgumentError("claim: unknown method");
}

absl::Status ClaimTracker::Add(double value) {
  if (TwoArm(claim_.method)) {
    return absl::InvalidArgumentError("claim: a two-arm claim takes pairs (AddPair), not Add");
  }
  if (claim_.method == Method::kRate) {
    if (value != 0 && value != 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("claim: a rate's value must be 0 or 1, got ", value));
    }
    std::get<BernoulliCs>(cs_).Add(value == 1);
  } else {
    if (!(value >= claim_.lo && value <= claim_.hi)) {
      return absl::InvalidArgumentError(absl::StrCat("claim: value ", value, " is outside [",
                                                     claim_.lo, ", ", claim_.hi,
                                                     "]; widen the statistic's bounds"));
    }
    if (auto* b = std::get_if<BettingCs>(&cs_)) {
      b->Add(value);
    } else {
      std::get<EmpiricalBernsteinCs>(cs_).Add(value);
    }
  }
  ++seeds_;
  return absl::OkStatus();
}

absl::Status ClaimTracker::AddPair(double a, double b) {
  if (!TwoArm(claim_.method)) {
    return absl::InvalidArgumentError("claim: a one-arm claim takes values (Add), not pairs");
  }
  if (claim_.method == Method::kSign) {
    if (std::isnan(a) || std::isnan(b)) {
      return absl::InvalidArgumentError(
          "claim: a pair holds NaN; a run that never reached the "
          "criterion is +inf, not NaN");
    }
    std::get<SignCs>(cs_).AddPair(a, b);
  } else {
    const auto in = [&](double x) { return x >= claim_.lo && x <= claim_.hi; };
    if (!in(a) || !in(b)) {
      return absl::InvalidArgumentError(absl::StrCat("claim: pair (", a, ", ", b, ") is outside [",
                                                     claim_.lo, ", ", claim_.hi,
                                                     "]; widen the statistic's bounds"));
    }
    std::get<PairedMeanCs>(cs_).AddPair(a, b);
  }
  ++seeds_;
  return absl::OkStatus();
}

namespace {

// The confidence sequence behind each kind of tracker.
template <class Cs>
const auto& Underlying(const Cs& cs) {
  if constexpr (std::is_same_v<Cs, SignCs> || std::is_same_v<Cs, PairedMeanCs>) {
    return cs.cs();
  } else {
    return cs;
  }
}

template <class Cs>
Evaluation EvaluateCs(const Claim& c, const Cs& cs, int64_t seeds) {
  Evaluation e;
  e.interval = cs.interval();
  e.seeds = seeds;
  e.used = cs.n();
  switch (c.relation) {
    case Relation::kAtLeast:
      e.p_held = cs.PValueBelow(c.threshold);
      e.p_not_held = cs.PValueAbove(c.threshold);
      break;
    case Relation::kAtMost:
      e.p_held = cs.PValueAbove(c.threshold);
      e.p_not_held = cs.PValueBelow(c.threshold);
      break;
    case Relation::kBetter:
    case Relation::kNotWorse: {
      const double t = c.relation == Relation::kNotWorse ? -c.margin
                       : c.method == Method::kSign       ? 0.5
                                                         : 0.0;
      e.p_held = cs.PValueBelow(t);
      e.p_not_held = cs.PValueAbove(t);
      break;
    }
    case Relation::kNotBetter: {
      // kBetter's e-process with held and not held exchanged.
      const double t = c.method == Method::kSign ? 0.5 : 0.0;
      e.p_held = cs.PValueAbove(t);
      e.p_not_held = cs.PValueBelow(t);
      break;
    }
    case Relation::kEquivalent:
      // Two one-sided tests: held needs both sides; not held needs either.
      // The two sides are the two halves of one hedged e-process (each
      // tested at alpha / 2), so the minimum stays a valid p-value.
      e.p_held = std::max(cs.PValueBelow(-c.margin), cs.PValueAbove(c.margin));
      e.p_not_held = std::min(cs.PValueBelow(c.margin), cs.PValueAbove(-c.margin));
      break;
  }
  const bool held = e.p_held <= c.alpha;
  const bool not_held = e.p_not_held <= c.alpha;
  e.contradictory = (held && not_held) || cs.empty();
  if (e.contradictory) {
    e.verdict = Verdict::kUndecided;
  } else if (held) {
    e.verdict = Verdict::kHeld;
  } else if (not_held) {
    e.verdict = Verdict::kDidNotHold;
  }
  return e;
}

}  // namespace

Evaluation ClaimTracker::Evaluate() const {
  return std::visit([&](const auto& cs) { return EvaluateCs(claim_, Underlying(cs), seeds_); },
                    cs_);
}

absl::StatusOr<Evaluation> EvaluateClaim(const Claim& claim, std::span<const double> a,
                                         std::span<const double> b) {
  absl::StatusOr<ClaimTracker> tracker = ClaimTracker::Create(claim);
  if (!tracker.ok()) return tracker.status();
  if (TwoArm(claim.method)) {
    if (a.size() != b.size()) {
      return absl::InvalidArgumentError(absl::StrCat("claim: arm A has ", a.size(),
                                                     " seeds and arm B ", b.size(),
                                                     "; pairs need the same seeds"));
    }
    for (size_t i = 0; i < a.size(); ++i) {
      if (absl::Status s = tracker->AddPair(a[i], b[i]); !s.ok()) return s;
    }
  } else {
    if (!b.empty()) return absl::InvalidArgumentError("claim: a one-arm claim takes no arm B");
    for (double x : a) {
      if (absl::Status s = tracker->Add(x); !s.ok()) return s;
    }
  }
  return tracker->Evaluate();
}

std::vector<bool> HolmRejections(std::span<const double> p_values, double alpha) {
  const size_t k = p_values.size();
  std::vector<size_t> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t i, size_t j) { return p_values[i] < p_values[j]; });
  std::vector<bool> rejected(k, false);
  for (size_t j = 0; j < k; ++j) {
    if (!(p_values[order[j]] <= alpha / static_cast<double>(k - j))) break;
    rejected[order[j]] = true;
  }
  return rejected;
}

std::vector<Verdict> FamilyVerdicts(std::span<const Evaluation> evaluations, double family_alpha) {
  std::vector<double> p_held, p_not_held;
  for (const Evaluation& e : evaluations) {
    p_held.push_back(e.p_held);
    p_not_held.push_back(e.p_not_held);
  }
  const std::vector<bool> held = HolmRejections(p_held, family_alpha);
  const std::vector<bool> not_held = HolmRejections(p_not_held, family_alpha);
  std::vector<Verdict> verdicts(evaluations.size(), Verdict::kUndecided);
  for (size_t i = 0; i < evaluations.size(); ++i) {
    if (evaluations[i].contradictory || (held[i] && not_held[i])) continue;
    if (held[i]) verdicts[i] = Verdict::kHeld;
    if (not_held[i]) verdicts[i] = Verdict::kDidNotHold;
  }
  return verdicts;
}

}  // namespace mmrl::stats
