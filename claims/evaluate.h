// Deciding a sweep's claims (sweep.proto `Claim`) from a results store: the
// claims are read from the sweep's stored specification (sweeps.spec), each
// done run's statistic from its trials, and each claim is decided by the
// anytime-valid confidence sequence of stats/decisions.h (its method's paper
// is cited there: Robbins 1970 for a rate, Waudby-Smith & Ramdas 2024 for a
// bounded mean by betting, the sign and paired-mean CSs of stats/paired.h),
// the values fed in ascending seed order (a two-arm claim: the seeds both arms
// have done, paired), and across the sweep's claims by Holm's step-down on the
// anytime-valid p-values (Holm 1979; stats::FamilyVerdicts) at the sweep's
// claims_alpha.
//
// The per-run statistics (Statistic.Kind):
//   FINAL                mean of the last fifth of the trials, of steps (hunting) or of the
//                        non-NULL rewards (pendulum): dashboard/analysis.h FinalValue
//   SUCCESS              hunting: FINAL <= success_steps; pendulum: SPEC 8's L <= within_trials
//   TRIALS_TO_CRITERION  hunting: the last trial of the first full 200-trial epoch with mean
//                        steps <= 10; pendulum: L (checks/spec8.h); +inf if never
//   TRIAL_METRIC         the mean of `metric` over the window (non-NULL values)
//   MODULE_METRIC        per trial, `metric` over the modules (mean, min, max, or one
//                        module), then the mean over the window
//   CHECK                a figure check registered by name (claims/run_checks.h)
// A two-arm sign claim's a_scale multiplies arm A's value before the pair is
// compared.
// A run whose statistic is not measurable (NaN: no stored value in the
// window) is left out and counted in `missing`.
//
// Thread safety: the functions are pure but for the reader they use (one
// thread at a time, store/results_reader.h).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "mmrl/v1/sweep.pb.h"
#include "server/store/results_reader.h"
#include "stats/decisions.h"

namespace mmrl::claims {

// The constants the report uses too (dashboard/report_data.h,
// dashboard/analysis.h; tests/claims/evaluate_test.cc checks they agree).
inline constexpr int kHuntingEpoch = 200;             // trials per epoch
inline constexpr double kHuntingCriterionSteps = 10;  // SPEC 8: "epoch 2 <= 10"

// One run's stored trials, indexed by trial - 1 (NaN where NULL).
struct RunTrials {
  std::string experiment;
  std::vector<double> steps, reward, upright;
  std::map<std::string, std::vector<double>> metrics;  // trial_metrics by name
  std::vector<int> condition = {};  // the trial's condition (prey kind; the pendulum's parameters)
  // Per-module metrics by name: [trial - 1][module] (NaN where NULL).
  std::map<std::string, std::vector<std::vector<double>>> module_metrics = {};
  // A run recorded as epochs (config.proto Recording.trials EPOCHS): its
  // trial_epochs rows summed over the conditions, in trial order, and the
  // vectors above empty. A mean over whole epochs is the same number as over
  // the trials (steps are integers: their sums are exact in any order).
  struct Epoch {
    int first = 0, last = 0;
    int64_t trials = 0, steps = 0;
    double reward = 0;  // the non-NaN rewards' sum
    int64_t reward_trials = 0;
  };
  std::vector<Epoch> epochs = {};
  // The run's trials: steps.size(), or the last epoch's last trial.
  int count() const { return epochs.empty() ? static_cast<int>(steps.size()) : epochs.back().last; }
};

// The statistic of one run (see the table above; CHECK needs the store:
// NaN here, the value comes from RunCheckValue); NaN if not measurable.
double RunStatistic(const v1::Statistic& statistic, const RunTrials& run);

// What a claim's `statistic` reads of a done run (`spec`: its configuration):
// its trials, or its epochs where it was recorded as epochs (DATA_LOSS when
// they do not cover its trials), and the per-trial or per-module values the
// statistic names.
absl::StatusOr<RunTrials> ReadRunTrials(store::ResultsReader& reader, const store::DoneRunRow& row,
                                        const v1::RunSpec& spec, const v1::Statistic& statistic);

// A claim's state after one more seed (a pair, for two arms) was added: the
// confidence sequence as it narrowed. Every CS of stats/ reports its running
// intersection (stats/interval.h), so each step's interval lies inside the
// one before (a betting CS's grid rounding is outward and also intersected:
// betting_cs.h).
struct SeedStep {
  int64_t seed = 0;   // the seed added
  int64_t seeds = 0;  // seeds (pairs) added so far, this one included
  stats::Interval interval;
  stats::Verdict verdict = stats::Verdict::kUndecided;  // the claim's own, at its alpha
};

// One claim, decided.
struct ClaimResult {
  v1::Claim claim;             // as stored
  std::string statistic_text;  // "final mean steps (last fifth of the trials)"
  std::string arms_text;       // "A: agent=mmrl modules=4 vs B: agent=flat-q"
  std::string relation_text;   // "A better than B (sign by seed: P(A better) > 1/2)"
  stats::Claim stats_claim;
  // Not OK: the claim could not be decided from the store (e.g. a run's value
  // outside the statistic's bounds); the verdict is then undecided.
  absl::Status status;
  stats::Evaluation evaluation;
  stats::Verdict own_verdict = stats::Verdict::kUndecided;     // at the claim's alpha
  stats::Verdict family_verdict = stats::Verdict::kUndecided;  // Holm at claims_alpha
  std::vector<int64_t> seeds;                                  // the seeds used, ascending
  // The statistic per seed of `seeds`, as fed to the confidence sequence (arm
  // A times a_scale); b_values empty for a one-arm claim.
  std::vector<double> a_values, b_values;
  int missing = 0;  // done runs of an arm left out: not measurable, or its pair not done
  // After every seed of `seeds`, in that order; the last step's interval and
  // own verdict are the evaluation's. Empty if no seed was added.
  std::vector<SeedStep> history;
};

struct SweepClaims {
  std::string sweep;
  double family_alpha = 0.05;
  int64_t runs_not_done = 0;  // of the sweep: not in any claim yet
  std::vector<ClaimResult> claims;
};

// What a caller that decides a sweep's claims again and again keeps between
// the decisions (`mmrl run-sweep`'s adaptive seeds, the coordinator's), so
// that each decision parses and reads only the runs done since the one before:
// - the run configurations as runner::FromJson parses them, by their JSON
//   (~50 us each, a third of a decision's CPU);
// - each statistic of each done run, by run id: a done run's rows never
//   change (ResultsStore::CommitRuns refuses a run already done, and retries
//   re-queue only failed and cancelled runs), so neither does its statistic.
// For the runs of one store. Not thread-safe.
class DecisionCache {
 public:
  // (run id, the v1::Statistic serialized) -> the run's statistic
  using Values = std::map<std::pair<int64_t, std::string>, double>;

  const absl::StatusOr<v1::RunSpec>& Parse(const std::string& config_json);
  // Takes `spec` as what Parse(config_json) gives, without parsing: for a
  // caller that printed config_json from spec (runner::ToJson, whose JSON
  // parses back to an equal message; tests/runner/resolved_config_golden_test.cc
  // checks it for every shipped run). A JSON already held is left as it is.
  void Prime(const std::string& config_json, const v1::RunSpec& spec);
  size_t configs() const { return by_json_.size(); }
  size_t values() const { return values_.size(); }

 private:
  friend absl::StatusOr<std::optional<SweepClaims>> EvaluateSweepClaims(store::ResultsReader&,
                                                                        const std::string&,
                                                                        DecisionCache*);
  // Node-based: the specs stay where they are while more are parsed.
  std::unordered_map<std::string, absl::StatusOr<v1::RunSpec>> by_json_;
  Values values_;
};

// The claims of `sweep` decided on its done runs; empty if the sweep states
// no claims. NOT_FOUND if there is no such sweep; DATA_LOSS if its stored
// specification is not JSON of a sweep. `cache`, if given, holds what earlier
// decisions on this store parsed and computed (else it is all done anew).
absl::StatusOr<std::optional<SweepClaims>> EvaluateSweepClaims(store::ResultsReader& reader,
                                                               const std::string& sweep,
                                                               DecisionCache* cache = nullptr);
// The same for every sweep with claims (sweep_id order), or only `sweep`; a
// sweep whose stored specification does not parse is left out (it states no
// claims this build can read). Fields of a newer build are ignored.
absl::StatusOr<std::vector<SweepClaims>> EvaluateStoreClaims(
    store::ResultsReader& reader, const std::optional<std::string>& sweep);

// The values of the claim's parameter it is decided against, ascending: the
// threshold (AT_LEAST, AT_MOST), 1/2 (BETTER by sign: q), 0 (BETTER by mean
// difference), -margin (NOT_WORSE), -margin and +margin (EQUIVALENT), as
// stats/decisions.cc tests them.
std::vector<double> DecisionBoundaries(const stats::Claim& claim);
// What the interval is an interval of: "rate", "mean", "q = P(A better | no
// tie)", "mean of A - B" (or "mean of B - A (lower is better)": > 0 when A is
// better either way).
std::string ParameterText(const stats::Claim& claim);

// "held", "did not hold", "undecided at N seeds".
std::string VerdictText(stats::Verdict verdict, int64_t seeds);
// The text of an arm's selector: "agent=mlqc modules=4" ("every run" if empty).
std::string SelectorText(const v1::ArmSelector& selector);

}  // namespace mmrl::claims
