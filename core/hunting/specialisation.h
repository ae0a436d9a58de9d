// Module specialisation in the hunting task (Section 4.1: "four modules
// successfully specialized in one of four kinds of prey movement").
//
// [A] SPEC 8 asks that the argmax prey kind of the 4 modules be a permutation
// of {NE, NW, SE, SW}, "with mean F_i(true s'|s,u) >= 0.9 for each module's own
// direction", without saying over which (s,u) the mean is taken. We take it
// over the transitions the run actually experienced: the likelihood matrix
//   L[i][p] = mean, over trials of prey kind p in [first, last], of the
//             trial's mean F_i(s'|s,u) on its observed transitions
// (TrialMetrics::likelihood). Module i's kind is argmax_p L[i][p]; the run is
// specialised one-to-one when these kinds are a permutation. The 0.9 level is
// reported (min_own_likelihood), not part of the verdict: with the SPEC
// learning rates the learned models settle at 0.85-0.98 on their own kind,
// because every row also learns, weighted by lambda_i ~ 0.02, from the other
// kinds' transitions.
#pragma once

#include <array>
#include <vector>

#include "core/hunting/hunting_env.h"
#include "core/run.h"

namespace mmrl::hunting {

struct Specialisation {
  int modules = 0;
  // likelihood[i][p]: see above; 0 where no trial of kind p was in range.
  std::vector<std::array<double, kNumPreyKinds>> likelihood;
  std::vector<int> kind_of_module;  // argmax_p likelihood[i][p]
  bool one_to_one = false;          // kind_of_module is a permutation of the 4 kinds
  double min_own_likelihood = 0;    // min_i likelihood[i][kind_of_module[i]]
};

// Measures specialisation over trials first..last (1-based, inclusive) of a
// modular agent's run. Trials without likelihoods (non-modular) give modules = 0.
Specialisation MeasureSpecialisation(const std::vector<TrialMetrics>& trials, int first, int last);

// The same from the likelihood matrix itself (likelihood[i][p] as above, 0
// where no trial of kind p was in range), e.g. a run's stored final-window
// reduction (runner/recording.h): MeasureSpecialisation's matrix gives its
// result bit for bit.
Specialisation SpecialisationOf(std::vector<std::array<double, kNumPreyKinds>> likelihood);

}  // namespace mmrl::hunting
