// A sweep's claims (sweep.proto `Claim`) as the statistics library decides
// them: which runs an arm selects, what a claim's statistic is and how it maps
// onto a stats::Claim (relation, method, bounds, alpha), and the checks made
// when a sweep is planned (ExpandSweep calls ValidateClaims), so that a claim
// that cannot be decided is refused before anything is written.
//
// The mapping (stats/decisions.h):
//   AT_LEAST / AT_MOST on SUCCESS            kRate (Robbins's mixture), p0 = threshold
//   AT_LEAST / AT_MOST on FINAL, TRIAL_METRIC kBettingMean in [lo, hi], c = threshold
//   BETTER, REACHES_CRITERION_BEFORE         kSign: q = P(A_s better than B_s | no tie) > 1/2,
//                                            paired by seed (any values; never = +inf)
//   NOT_BETTER                               kSign, the complement: q <= 1/2
//   NOT_WORSE, EQUIVALENT                    kMeanDifference of A_s - B_s in [lo, hi]
//   CHECK (a registered check, kRunChecks)   as SUCCESS where the check is 0/1, as
//                                            FINAL otherwise (bounds [0, 1] or lo/hi)
// Trials to criterion is censored (+inf), so only the sign relations take it.
// A claim's a_scale multiplies arm A's value before a sign comparison.
//
// Thread safety: pure functions.
#pragma once

#include <span>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"
#include "mmrl/v1/sweep.pb.h"
#include "stats/decisions.h"

namespace mmrl::runner {

struct ExpandedRun;  // runner/sweep.h

inline constexpr double kDefaultClaimAlpha = 0.05;   // Claim.alpha and Sweep.claims_alpha unset
inline constexpr int kDefaultLearnedWithin = 100;    // Statistic.within_trials (SPEC 8: L <= 100)
inline constexpr double kDefaultSuccessSteps = 6.0;  // Statistic.success_steps (SPEC 8: MMRL <= 6)

// Whether the relation compares two arms.
bool IsTwoArm(v1::Claim::Relation relation);

// A figure check written in C++ (Statistic.kind CHECK): its name and what its
// per-run value is. The values are computed by claims/run_checks.cc (which
// checks at start-up that it computes exactly these); the table is here so
// that a sweep naming an unknown check is refused when it is planned.
struct RunCheckInfo {
  const char* name;        // "fig5-band"
  const char* experiment;  // the runs it reads: "hunting" or "pendulum"
  const char* text;        // what the value is, for the scorecard
  bool binary;             // 0/1 per run: a rate (Robbins's mixture)
  bool unit_range;         // the value is in [0, 1] (else statistic.lo / hi are required)
  bool higher_is_better;
};
std::span<const RunCheckInfo> RunChecks();
// nullptr if `name` is no registered check.
const RunCheckInfo* FindRunCheck(const std::string& name);
// A claim's a_scale (1 unset).
double AScale(const v1::Claim& claim);

// Whether the resolved `spec` is selected by `selector`. INVALID_ARGUMENT,
// prefixed by `where`, for a `where` key that is no configuration field or a
// value of the wrong type.
absl::StatusOr<bool> Selects(const v1::ArmSelector& selector, const v1::RunSpec& spec,
                             const std::string& where);

// The stats::Claim of `claim`, for runs like `example` (a resolved spec of
// arm A: its experiment fixes the statistic's units and steps' bounds).
// INVALID_ARGUMENT naming `where` and the field.
absl::StatusOr<stats::Claim> ToStatsClaim(const v1::Claim& claim, const v1::RunSpec& example,
                                          const std::string& where);

// Whether a larger value of the claim's statistic is better.
bool HigherIsBetter(const v1::Statistic& statistic, const std::string& experiment);

// Checks every claim of `sweep` against its expanded runs: names, relation,
// statistic (an unknown metric: a trial_metrics name is checked by running
// one trial of arm A's first run), arms (each selects at least one run, at
// most one per seed, all of one experiment; a two-arm claim's arms share a
// seed), alpha in (0, 1), margin > 0 where one is taken (and none elsewhere),
// claims_alpha in (0, 1). INVALID_ARGUMENT naming the field, e.g.
// "claims[1].arm_a: selects no run of the sweep".
absl::Status ValidateClaims(const v1::Sweep& sweep, std::span<const ExpandedRun> runs);

}  // namespace mmrl::runner
