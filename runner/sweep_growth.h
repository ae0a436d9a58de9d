// When a resubmitted sweep extends the stored one (issue 11, "sweeps that
// grow"): a sweep grows by more seeds, more values on a grid axis, more
// agents or more studies; every run already planned keeps its key and its
// configuration, so the done runs stay and only the new ones run. Any other
// change (trials, a `set` value, first_seed, a snapshot trial, a new grid
// axis, the description, ...) would change runs already planned or what the
// sweep means, and is refused naming the field. Adaptive seeds
// ({min, max, batch}) count by the seeds planned so far: a study may change
// its range (raise max, say) as long as no planned seed goes.
#pragma once

#include <string>

#include "mmrl/v1/sweep.pb.h"

namespace mmrl::runner {

// "" if `now` extends `stored` as above (or equals it); otherwise what
// changed, with its field path, e.g. "studies[0].trials: 100 -> 200".
std::string SweepGrowthError(const v1::Sweep& stored, const v1::Sweep& now);

// `now` (a sweep file, resubmitted) with the seeds its adaptive studies have
// planned in the stored sweep: a study adaptive in both and without
// planned_seeds of its own takes the stored count, raised to its min and cut
// at its max (a cut is then refused by SweepGrowthError as removed seeds).
v1::Sweep WithPlannedSeeds(const v1::Sweep& stored, v1::Sweep now);

}  // namespace mmrl::runner
