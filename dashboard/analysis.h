// The report's shared statistics, computed from ReportData: per group (runs
// that differ only by seed) the final performance with its intervals, trials
// to criterion, success and specialisation rates; rank tests of MMRL against
// the baselines; the scorecard's row type and verdicts. Which groups a figure
// shows and what it checks live in its section (dashboard/sections/); the
// SPEC 8 checks themselves in checks/.
//
// Pure functions, thread-safe.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "dashboard/report_data.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

// How an experiment's final performance is measured.
struct Metric {
  std::string name;  // "mean steps per trial"
  bool lower_is_better = true;
};
Metric MetricOf(const std::string& experiment);
// The final-window value of a run under MetricOf(its experiment).
double FinalValue(const RunInfo& run, const RunAggregate& agg);

// [A] Success of a hunting run: final mean steps within the band SPEC 8 sets
// for MMRL (<= 6.0). With a t_up column: the run learned (trials to criterion
// <= 100, SPEC 8 Fig. 7).
inline constexpr double kHuntingSuccessSteps = 6.0;
inline constexpr double kLearnedWithinTrials = 100;

struct GroupStats {
  int group = -1;
  std::vector<double> finals;  // per run, seed order
  MeanInterval t;              // Student-t, n - 1 df
  Interval bootstrap;          // percentile bootstrap of the mean, fixed seed
  bool has_criterion = false;
  MedianInterval criterion;  // trials to criterion (inf = never)
  int criterion_reached = 0;
  int success = 0, n = 0;
  Interval success_ci;
  std::string success_rule;
  int specialised = -1, spec_n = 0;  // -1: not a modular hunting agent
  Interval spec_ci;
};
std::vector<GroupStats> ComputeGroupStats(const ReportData& data);

// The oracle baselines (oracle-q, mlqc-oracle, mlqc-exact): told what the
// learners must infer; context in the figures, neither side of a comparison.
bool IsOracleAgent(const std::string& agent);
// True for the model-based modular agent(s) the paper proposes.
bool IsMmrlAgent(const std::string& agent);

// The fewest seed pairs with which a two-sided signed-rank test can reach
// p < 0.05 (2 / 2^6 = 0.031; with 5 pairs its floor is 0.0625).
inline constexpr int kMinPairs = 6;

// A group's final values by seed (the runs whose final value is a number).
std::map<int64_t, double> FinalsBySeed(const ReportData& data, int group);

// The two-sided rank test of group x against group y. Paired by seed (agents
// run with one seed face the same prey kinds, starts and noise: common random
// numbers) when the groups share at least kMinPairs seeds: the Wilcoxon
// signed-rank test over those seeds. Otherwise the unpaired Mann-Whitney test
// over every run of both.
struct RankTest {
  bool paired = false;
  SignedRank signed_rank;        // when paired: x = group x, y = group y, per common seed
  MannWhitney mann_whitney;      // when not paired
  double p = 1;                  // of the test used
  double a = 0.5;                // P(x larger): share of seed pairs, or U / (n1 n2); ties 1/2
  std::string Describe() const;  // "Wilcoxon signed-rank, 10 seed pairs: p = 0.002 (exact)"
};
RankTest CompareGroups(const ReportData& data, int x, int y);

struct Comparison {
  int mmrl_group = -1, baseline_group = -1;
  RankTest test;             // x = MMRL, y = the baseline
  double p_mmrl_better = 0;  // test.a or 1 - test.a, whichever direction is better
};
// Every MMRL group against the best configuration (best mean final
// performance) of each baseline agent that faces the same environment
// (Group::env_key: every env field equal, the pendulum's R among them, as the
// reward's scale depends on it) in the same sweep with the same number of
// trials: the comparison a sceptic would ask for.
std::vector<Comparison> ComputeComparisons(const ReportData& data,
                                           const std::vector<GroupStats>& stats);

// kUndecided: a claim whose confidence sequence still straddles its boundary
// at the seeds used (claims/evaluate.h).
enum class Verdict { kHeld, kNotHeld, kNotRun, kNotMeasurable, kUndecided };
const char* VerdictText(Verdict v);

// A row of the scorecard. The sections' rows (ComputeSectionRows) carry
// what their figure measures, with the fixed-seed reading of SPEC 8's band;
// the scorecard (ComputeScorecard) has one row per claim of the paper's
// sweeps, its verdict from the claim, and the section's measured text beside
// it (the section row whose `keys` name the claim).
struct ClaimResult {
  std::string figure;    // "Fig. 2"
  std::string claim;     // the paper's claim, one sentence (the scorecard: the claim's source)
  std::string band;      // the acceptance band (the scorecard: statistic, relation and arms)
  std::string measured;  // what the data says
  Verdict verdict = Verdict::kNotRun;
  // Section rows: the claims ("sweep/claim-name", sweeps/*.json) this row is
  // the measured context of.
  std::vector<std::string> keys = {};
  // Scorecard rows: the claim's tier ("floor", "goal", "the paper's words"),
  // its key, seeds used (-1: none), the interval text and the sweep's
  // family-wise alpha.
  std::string tier = {};
  std::string key = {};
  int64_t seeds = -1;
  std::string interval = {};
};

inline Verdict HeldIf(bool ok) { return ok ? Verdict::kHeld : Verdict::kNotHeld; }

// The stats of `group`, or nullptr.
const GroupStats* StatsOf(const std::vector<GroupStats>& stats, int group);

// Every section's rows (section.h), in the registry's order (report.cc): what
// each figure measures, with the fixed-seed reading of its band.
std::vector<ClaimResult> ComputeSectionRows(const ReportData& data,
                                            const std::vector<GroupStats>& stats);

// The paper's sweeps (scripts/reproduce.sh), in page order: their claim lists
// are the paper's claims.
bool IsPaperSweep(const std::string& sweep);
// The scorecard: one row per claim of the paper's sweeps that the store holds
// (data.sweep_claims, decided by claims/evaluate.h), in page order; each
// row's verdict is the claim's family verdict, its measured text the claim's
// interval and seeds, then the section row that names it. Empty for a store
// without the paper's sweeps.
std::vector<ClaimResult> ComputeScorecard(const ReportData& data,
                                          const std::vector<GroupStats>& stats);
// The scorecard's verdict of a decided claim.
Verdict ScorecardVerdict(const claims::ClaimResult& c);

// A value for the scorecard: "n/a" for NaN, "never" for +inf.
std::string FormatValue(double v, int digits = 3);
// "mean [lo, hi] (n=N)" of a Student-t interval.
std::string FormatMeanInterval(const MeanInterval& m, int digits = 2);
// "mlqc modules=2 trials=100 in figure4-6".
std::string GroupLabel(const ReportData& data, int g);

}  // namespace mmrl::dashboard

namespace mmrl::dashboard {
// The hunting task's optimum (core/hunting/optimum.h) for the environment in
// a run's stored configuration; NaN if the run is not a hunting run or its
// configuration does not parse.
double OptimumOf(const RunInfo& run);
}  // namespace mmrl::dashboard
