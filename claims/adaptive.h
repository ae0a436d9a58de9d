// Adaptive seeds (sweep.proto Study.seeds {min, max, batch}; issue 12 item 3):
// once every planned run of a sweep is done, its claims are decided
// (claims/evaluate.h: each claim's anytime-valid confidence sequence over the
// done runs in seed order, Holm across the claims), and every adaptive study
// that an undecided claim selects runs of (either arm) is planned `batch`
// more seeds, at most up to its max. The grown sweep is planned like any
// resubmission (store/sweep_plan.h: durable, the done runs kept); when its
// runs are done the step repeats, until every claim is decided or no study
// can grow.
//
// Why this stays valid: a confidence sequence holds uniformly over the number
// of seeds (Howard et al. 2021, "Time-uniform, nonparametric, nonasymptotic
// confidence sequences"; Ramdas et al. 2023, "Game-theoretic statistics and
// safe anytime-valid inference"), so stopping when a claim is decided does not
// bias the verdict, unlike adding seeds until p < 0.05. And the decision to
// add a batch depends only on the completed runs, read in seed order after
// every planned run is done: resuming, retrying or running on any number of
// workers plans the same seeds.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "claims/evaluate.h"
#include "mmrl/v1/farm.pb.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/sweep.h"

namespace mmrl::claims {

// What one decision step adds.
struct SeedBatch {
  v1::Sweep grown;                 // the stored sweep with more seeds planned
  std::vector<std::string> lines;  // per grown study: "studies[0]: seeds 11-20 (undecided: x, y)"
};

// True if `sweep` states claims and has an adaptive study: only such a
// sweep ever grows by itself.
bool HasAdaptiveSeeds(const v1::Sweep& sweep);

// The next batch for `stored` (the sweep as stored, its planned seeds
// included) given its claims decided on every planned run (`decided`:
// EvaluateSweepClaims of the same sweep, runs_not_done 0); nullopt when
// every claim is decided or no study an undecided claim selects can grow.
// A claim that could not be evaluated (ClaimResult::status) grows nothing.
// INVALID_ARGUMENT if `stored` does not expand. `expanded`, if given, is
// runner::ExpandSweep(stored) (a caller that holds its plan: run-sweep),
// else it is expanded here.
absl::StatusOr<std::optional<SeedBatch>> NextSeedBatch(
    const v1::Sweep& stored, const SweepClaims& decided,
    const std::vector<runner::ExpandedRun>* expanded = nullptr);

// The claims as `mmrl watch` and `status` show them (farm.proto ClaimState).
std::vector<v1::ClaimState> ClaimStates(const SweepClaims& decided);
// One line per claim: "  claim NAME: held at 10 seeds, interval [0.62, 1]",
// "  claim NAME: undecided at 20 seeds, interval [0.4, 0.9]".
std::string ClaimLines(const std::vector<v1::ClaimState>& claims);

}  // namespace mmrl::claims
