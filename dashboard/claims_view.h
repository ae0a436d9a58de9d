// The report's view of the claims that claims/evaluate.h decided (the
// section "Claims of your sweeps", sections/sweep_claims.cc): which figure a
// claim belongs to (from its sweep's name), the verdicts tallied figure by
// figure, the smallest effect its seeds can detect, and the chart of its
// confidence sequence narrowing seed by seed (a Vega-Lite spec, drawn by the
// page's inlined libraries like every chart of the report: no network).
//
// Pure functions, thread-safe. Internal to dashboard/.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "claims/evaluate.h"
#include "mmrl/v1/sweep.pb.h"
#include "stats/decisions.h"

namespace mmrl::dashboard {

// The figure of a sweep, from its name: "figure2" -> "Figure 2", "figure4-6"
// -> "Figures 4-6", "figure7-b2" and "figure5-exact" -> "Figure 7", "Figure
// 5" (a variant of the figure's experiment); any other name -> "sweep NAME".
std::string FigureOfSweep(std::string_view sweep);
// The figure's first number, for ordering; -1 for a sweep not named so.
int FigureNumberOfSweep(std::string_view sweep);

// The verdict the report shows for a claim: the family-wise one (Holm at the
// sweep's claims_alpha); undecided where the claim could not be decided.
stats::Verdict ShownVerdict(const claims::ClaimResult& claim);

// "floor", "goal", "the paper's words", "user" (sweep.proto Claim.Tier).
std::string TierText(v1::Claim::Tier tier);

// The claims of one figure (FigureOfSweep), with their verdicts counted.
struct FigureTally {
  std::string figure;
  int number = -1;                                 // FigureNumberOfSweep
  std::vector<const claims::ClaimResult*> claims;  // in sweep, then claim order
  int held = 0, not_held = 0, undecided = 0;       // by ShownVerdict
};
// The figures of `sweeps` in figure order (the named figures by number, then
// the other sweeps in store order); a sweep with no claims adds nothing.
std::vector<FigureTally> TallyByFigure(const std::vector<claims::SweepClaims>& sweeps);

// Defaults of SmallestDetectableEffectOf: a two-sided test at 5% with 80%
// power, the conventions of the report's "across seeds" section.
inline constexpr double kDetectAlpha = 0.05;
inline constexpr double kDetectPower = 0.8;
// The smallest standardised effect (Cohen's d) a fixed-n t test detects at
// the seeds the claim used (a yardstick of what these seeds can tell apart,
// not the anytime-valid decision): for two arms the two-sample test with n
// seeds per arm (dashboard/stats.h SmallestDetectableEffect, as the "across
// seeds" section), for one arm the one-sample test against the threshold,
// (t_{1-alpha/2, n-1} + t_{power, n-1}) / sqrt(n) (Cohen 1988, ch. 2). NaN
// below 2 seeds.
double SmallestDetectableEffectOf(const claims::ClaimResult& claim, double alpha = kDetectAlpha,
                                  double power = kDetectPower);

// The chart of the claim's history (ClaimResult::history): x the seeds used,
// the confidence sequence after each seed as a band (one step per seed,
// coloured by the claim's own verdict at that seed), and a dashed rule at
// each value the claim is decided against (claims::DecisionBoundaries). The
// Vega-Lite spec without "$schema", as Page::Chart takes it; "" if the
// history is empty.
std::string HistoryChartSpec(const claims::ClaimResult& claim);

}  // namespace mmrl::dashboard
