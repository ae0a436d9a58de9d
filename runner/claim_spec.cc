#include "runner/claim_spec.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "base/status_macros.h"
#include "runner/config.h"
#include "runner/metrics_rules.h"
#include "runner/recording.h"
#include "runner/registry.h"
#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

absl::Status Invalid(const std::string& where, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", what));
}

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
}

bool IsMarginRelation(v1::Claim::Relation r) {
  return r == v1::Claim::NOT_WORSE || r == v1::Claim::EQUIVALENT;
}

// Whether the statistic measures steps (bounded by the run's max steps).
bool MeasuresSteps(const v1::Statistic& s, const std::string& experiment) {
  return (s.kind() == v1::Statistic::FINAL && experiment == "hunting") ||
         (s.kind() == v1::Statistic::TRIAL_METRIC && s.metric() == "steps");
}

// The statistic's bounds [lo, hi], for the mean methods.
absl::Status SetBounds(const v1::Statistic& s, const v1::RunSpec& example, const std::string& where,
                       stats::Claim* c) {
  const RunCheckInfo* check = s.kind() == v1::Statistic::CHECK ? FindRunCheck(s.check()) : nullptr;
  if (s.kind() == v1::Statistic::SUCCESS ||
      (check != nullptr && check->unit_range && !(s.has_lo() && s.has_hi()))) {
    c->lo = 0;
    c->hi = 1;
    return absl::OkStatus();
  }
  // A module's mean responsibility and predicted likelihood lie in [0, 1].
  if (s.kind() == v1::Statistic::MODULE_METRIC &&
      (s.metric() == "responsibility" || s.metric() == "likelihood") &&
      !(s.has_lo() && s.has_hi())) {
    c->lo = 0;
    c->hi = 1;
    return absl::OkStatus();
  }
  if (MeasuresSteps(s, example.experiment()) && !(s.has_lo() && s.has_hi())) {
    MMRL_ASSIGN_OR_RETURN(MetricsRules rules, MetricsRulesOf(example));
    c->lo = s.has_lo() ? s.lo() : rules.shape.min_steps;
    c->hi = s.has_hi() ? s.hi() : rules.shape.max_steps;
    return absl::OkStatus();
  }
  if (!s.has_lo() || !s.has_hi()) {
    return Invalid(absl::StrCat(where, ".statistic.", s.has_lo() ? "hi" : "lo"),
                   "a mean relation needs the statistic's bounds: give statistic.lo and "
                   "statistic.hi in its units (the betting confidence sequence assumes every "
                   "run's value lies in [lo, hi])");
  }
  if (!(s.lo() < s.hi())) {
    return Invalid(where + ".statistic.hi",
                   absl::StrCat("must exceed lo (got lo = ", s.lo(), ", hi = ", s.hi(), ")"));
  }
  c->lo = s.lo();
  c->hi = s.hi();
  return absl::OkStatus();
}

bool IsSignRelation(v1::Claim::Relation r) {
  return r == v1::Claim::BETTER || r == v1::Claim::NOT_BETTER ||
         r == v1::Claim::REACHES_CRITERION_BEFORE;
}

// The registered checks (claims/run_checks.cc computes them). The 0/1 checks
// of SPEC 8's figures (checks/spec8.h, checks/mlqc_model.h); NaN where a run
// has nothing to check (e.g. fig5-band on a seed that did not learn).
constexpr RunCheckInfo kRunChecks[] = {
    {"hunting-specialised", "hunting",
     "modules specialised one-to-one (argmax prey kinds of the modules' likelihoods over the "
     "final fifth a permutation; core/hunting/specialisation.h)",
     true, true, true},
    {"hunting-specialised-f90", "hunting",
     "one-to-one and every module's mean F_i on its own kind >= 0.9 (SPEC 8's wording)", true, true,
     true},
    {"fig3-prediction", "hunting",
     "share of modules whose F_i(.|(2,1), stay) peaks at (2,1) + p_i with probability >= 0.9 "
     "(latest snapshot)",
     false, true, true},
    {"fig3-value", "hunting",
     "share of modules whose 5 highest cells of V_i are the one-step cells {h - p_i} (latest "
     "snapshot)",
     false, true, true},
    {"fig3-prediction-all", "hunting", "every module's prediction map passes (0/1)", true, true,
     true},
    {"fig3-value-all", "hunting", "every module's value map passes (0/1)", true, true, true},
    {"fig5-band", "pendulum",
     "Fig. 5 band at the latest model snapshot (a bottom module: a21 in [-12, -4], Q_tt < 0, max "
     "Re eig(A - BK) > 0; a top module: a21 in [4, 12], Q_tt > 0, reward peak within 0.5 rad of "
     "pi, max Re eig < 1/(2 tau)), seeds that learned (L <= 100) only",
     true, true, true},
    {"fig5-band-any", "pendulum", "the Fig. 5 band at the latest model snapshot, every seed", true,
     true, true},
    {"fig7-learned-by-40", "pendulum",
     "L <= 40, seeds that learned (L <= 100) only: a rate >= 1/2 is a median L <= 40", true, true,
     true},
    {"fig7-retention", "pendulum",
     "retention: fraction of the last 10 trials (91-100 of 100) with upright_time >= 10 s, "
     "seeds that learned only",
     false, true, true},
    {"fig8-both-sides", "pendulum",
     "at the switch trial a module with a21 < 0 and one with a21 > 0", true, true, true},
    {"fig8-two-two", "pendulum", "at the switch trial 2 modules with a21 < 0 and 2 with a21 > 0",
     true, true, true},
    {"fig8-b-not-collapsed", "pendulum",
     "the largest module b at the switch trial >= 0.5 (runs that learn b only)", true, true, true},
    {"fig8-cover", "pendulum",
     "at the last trial a module in each of short |a21| in [4, 14] and long |a21| in [0.3, 2.5], "
     "both signs",
     true, true, true},
    {"fig8-short-reward-early", "pendulum",
     "average reward (reward / trial time) on the 10 {1,1} trials up to the switch", false, false,
     true},
    {"fig8-short-reward-late", "pendulum",
     "average reward on the {1,1} trials of the last 20 (after the switch)", false, false, true},
    {"fig8-long-upright-late", "pendulum",
     "fraction of the long {0.2,10} trials of the last 20 with upright_time >= 10 s", false, true,
     true},
};

}  // namespace

std::span<const RunCheckInfo> RunChecks() { return kRunChecks; }

const RunCheckInfo* FindRunCheck(const std::string& name) {
  for (const RunCheckInfo& c : kRunChecks) {
    if (name == c.name) return &c;
  }
  return nullptr;
}

double AScale(const v1::Claim& claim) { return claim.has_a_scale() ? claim.a_scale() : 1.0; }

bool IsTwoArm(v1::Claim::Relation r) {
  return r == v1::Claim::BETTER || r == v1::Claim::NOT_WORSE || r == v1::Claim::EQUIVALENT ||
         r == v1::Claim::REACHES_CRITERION_BEFORE || r == v1::Claim::NOT_BETTER;
}

absl::StatusOr<bool> Selects(const v1::ArmSelector& selector, const v1::RunSpec& spec,
                             const std::string& where) {
  if (!selector.experiment().empty() && selector.experiment() != spec.experiment()) return false;
  if (!selector.agent().empty() && selector.agent() != spec.agent()) return false;
  if (selector.trials() != 0 && selector.trials() != spec.trials()) return false;
  const std::map<std::string, google::protobuf::Value> sorted(selector.where().begin(),
                                                              selector.where().end());
  for (const auto& [key, value] : sorted) {
    const std::string at = absl::StrCat(where, ".where[\"", key, "\"]");
    const absl::StatusOr<std::string> text = SweepValueText(value);
    if (!text.ok()) return Invalid(at, std::string(text.status().message()));
    // Compare canonical texts: the value applied to a copy of the run's
    // configuration, against the run's own (enum names in any case, numbers
    // in any notation).
    v1::RunSpec wanted = spec;
    if (!ApplyOverride(&wanted, key, *text).ok()) return false;  // not a field of this run
    absl::StatusOr<std::string> want = ParameterText(wanted, key);
    absl::StatusOr<std::string> have = ParameterText(spec, key);
    if (!want.ok() || !have.ok() || *want != *have) return false;
  }
  return true;
}

bool HigherIsBetter(const v1::Statistic& s, const std::string& experiment) {
  if (s.has_higher_is_better()) return s.higher_is_better();
  switch (s.kind()) {
    case v1::Statistic::FINAL:
      return experiment != "hunting";  // steps (hunting) lower, reward higher
    case v1::Statistic::SUCCESS:
      return true;
    case v1::Statistic::TRIALS_TO_CRITERION:
      return false;
    case v1::Statistic::CHECK: {
      const RunCheckInfo* check = FindRunCheck(s.check());
      return check == nullptr || check->higher_is_better;
    }
    default:
      return s.metric() != "steps";
  }
}

absl::StatusOr<stats::Claim> ToStatsClaim(const v1::Claim& claim, const v1::RunSpec& example,
                                          const std::string& where) {
  stats::Claim c;
  c.alpha = claim.has_alpha() ? claim.alpha() : kDefaultClaimAlpha;
  if (!(c.alpha > 0 && c.alpha < 1)) {
    return Invalid(where + ".alpha", absl::StrCat("must be in (0, 1), got ", c.alpha));
  }
  const v1::Claim::Relation r = claim.relation();
  if (r == v1::Claim::RELATION_UNSPECIFIED) {
    return Invalid(where + ".relation",
                   "missing: AT_LEAST, AT_MOST, BETTER, NOT_BETTER, NOT_WORSE, EQUIVALENT or "
                   "REACHES_CRITERION_BEFORE");
  }
  const v1::Statistic& s = claim.statistic();
  if (s.kind() == v1::Statistic::KIND_UNSPECIFIED) {
    return Invalid(where + ".statistic.kind",
                   "missing: FINAL, SUCCESS, TRIALS_TO_CRITERION, TRIAL_METRIC, MODULE_METRIC or "
                   "CHECK");
  }
  const RunCheckInfo* check = nullptr;
  if (s.kind() == v1::Statistic::CHECK) {
    check = FindRunCheck(s.check());
    if (check == nullptr) {
      std::vector<std::string> known;
      for (const RunCheckInfo& k : kRunChecks) known.push_back(k.name);
      return Invalid(
          where + ".statistic.check",
          absl::StrCat(s.check().empty() ? "missing" : "unknown check '" + s.check() + "'",
                       " (the registered checks: ", absl::StrJoin(known, ", "), ")"));
    }
    if (example.experiment() != check->experiment) {
      return Invalid(where + ".statistic.check",
                     absl::StrCat("'", s.check(), "' reads ", check->experiment,
                                  " runs; arm_a "
                                  "selects ",
                                  example.experiment(), " runs"));
    }
  } else if (!s.check().empty()) {
    return Invalid(where + ".statistic.check", "belongs to kind CHECK only");
  }
  if (claim.has_a_scale()) {
    if (!IsSignRelation(r)) {
      return Invalid(where + ".a_scale",
                     absl::StrCat(v1::Claim::Relation_Name(r),
                                  " takes no a_scale (only the sign relations BETTER, NOT_BETTER "
                                  "and REACHES_CRITERION_BEFORE do)"));
    }
    if (!(claim.a_scale() > 0) || !std::isfinite(claim.a_scale())) {
      return Invalid(where + ".a_scale",
                     absl::StrCat("must be > 0 and finite, got ", claim.a_scale()));
    }
  }
  if (IsMarginRelation(r)) {
    if (!(claim.margin() > 0)) {
      return Invalid(where + ".margin",
                     absl::StrCat("must be > 0 (a distance in the statistic's units, which way "
                                  "is better comes from the statistic), got ",
                                  claim.margin()));
    }
  } else if (claim.margin() != 0) {
    return Invalid(where + ".margin", absl::StrCat(v1::Claim::Relation_Name(r),
                                                   " takes no margin (only NOT_WORSE and "
                                                   "EQUIVALENT do), got ",
                                                   claim.margin()));
  }
  if (IsTwoArm(r) && claim.threshold() != 0) {
    return Invalid(where + ".threshold",
                   absl::StrCat(v1::Claim::Relation_Name(r),
                                " compares two arms and takes no threshold (only AT_LEAST and "
                                "AT_MOST do)"));
  }
  const bool censored = s.kind() == v1::Statistic::TRIALS_TO_CRITERION;
  if (r == v1::Claim::REACHES_CRITERION_BEFORE && !censored) {
    return Invalid(where + ".statistic.kind",
                   "REACHES_CRITERION_BEFORE compares trials to criterion: use "
                   "TRIALS_TO_CRITERION (or BETTER for another statistic)");
  }
  if (censored && !IsSignRelation(r)) {
    return Invalid(where + ".relation",
                   "trials to criterion is censored (never = +inf) and has no mean: compare it "
                   "with BETTER / NOT_BETTER / REACHES_CRITERION_BEFORE, or state a rate with "
                   "SUCCESS");
  }
  if (((s.kind() == v1::Statistic::TRIAL_METRIC && s.metric() != "steps" &&
        s.metric() != "reward" && s.metric() != "upright_time") ||
       s.kind() == v1::Statistic::MODULE_METRIC) &&
      !s.has_higher_is_better() && IsTwoArm(r)) {
    return Invalid(where + ".statistic.higher_is_better",
                   "say which way is better for metric '" + s.metric() + "'");
  }
  c.higher_is_better = HigherIsBetter(s, example.experiment());
  c.threshold = claim.threshold();
  c.margin = claim.margin();
  switch (r) {
    case v1::Claim::AT_LEAST:
    case v1::Claim::AT_MOST:
      c.relation = r == v1::Claim::AT_LEAST ? stats::Relation::kAtLeast : stats::Relation::kAtMost;
      if (s.kind() == v1::Statistic::SUCCESS || (check != nullptr && check->binary)) {
        c.method = stats::Method::kRate;
        if (!(c.threshold >= 0 && c.threshold <= 1)) {
          return Invalid(where + ".threshold",
                         absl::StrCat("a rate's p0 must be in [0, 1], got ", c.threshold));
        }
      } else {
        c.method = stats::Method::kBettingMean;
        MMRL_RETURN_IF_ERROR(SetBounds(s, example, where, &c));
        if (!(c.threshold >= c.lo && c.threshold <= c.hi)) {
          return Invalid(where + ".threshold",
                         absl::StrCat(c.threshold, " is outside the statistic's range [", c.lo,
                                      ", ", c.hi, "]"));
        }
      }
      break;
    case v1::Claim::BETTER:
    case v1::Claim::REACHES_CRITERION_BEFORE:
      c.relation = stats::Relation::kBetter;
      c.method = stats::Method::kSign;
      break;
    case v1::Claim::NOT_BETTER:
      c.relation = stats::Relation::kNotBetter;
      c.method = stats::Method::kSign;
      break;
    case v1::Claim::NOT_WORSE:
    case v1::Claim::EQUIVALENT:
      c.relation =
          r == v1::Claim::NOT_WORSE ? stats::Relation::kNotWorse : stats::Relation::kEquivalent;
      c.method = stats::Method::kMeanDifference;
      MMRL_RETURN_IF_ERROR(SetBounds(s, example, where, &c));
      break;
    default:
      return Invalid(where + ".relation", "unknown relation");
  }
  if (absl::Status st = stats::ValidateClaim(c); !st.ok()) {
    return Invalid(where, std::string(st.message()));
  }
  return c;
}

namespace {

// The runs `selector` selects, checked: at least one, one per seed, one
// experiment. `field` is "claims[i].arm_a".
absl::StatusOr<std::vector<const ExpandedRun*>> ArmRuns(const v1::ArmSelector& selector,
                                                        std::span<const ExpandedRun> runs,
                                                        const std::string& field) {
  std::vector<const ExpandedRun*> out;
  std::map<uint64_t, const ExpandedRun*> by_seed;
  for (const ExpandedRun& run : runs) {
    MMRL_ASSIGN_OR_RETURN(bool selected, Selects(selector, run.spec, field));
    if (!selected) continue;
    if (!out.empty() && out.front()->spec.experiment() != run.spec.experiment()) {
      return Invalid(
          field, absl::StrCat("selects runs of two experiments (", out.front()->spec.experiment(),
                              " and ", run.spec.experiment(), "); add an experiment"));
    }
    auto [it, inserted] = by_seed.emplace(run.spec.seed(), &run);
    if (!inserted) {
      return Invalid(field, absl::StrCat("selects two runs of seed ", run.spec.seed(), " ('",
                                         it->second->run_key, "' and '", run.run_key,
                                         "'); add an agent or a `where` that picks one "
                                         "configuration"));
    }
    out.push_back(&run);
  }
  if (out.empty()) return Invalid(field, "selects no run of the sweep");
  return out;
}

// A TRIAL_METRIC's metric: steps and reward are always stored; any other
// name must be one the runs report (checked on one trial of `example`).
absl::Status CheckMetric(const v1::Statistic& s, const v1::RunSpec& example,
                         const std::string& where) {
  const std::string field = where + ".statistic.metric";
  if (s.metric().empty()) return Invalid(field, "missing: steps, reward, upright_time, ...");
  if (s.metric() == "steps" || s.metric() == "reward") return absl::OkStatus();
  absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(example);
  if (!run.ok()) return Invalid(field, std::string(run.status().message()));
  TrialMetrics trial;
  (*run)->RunTrial(&trial);
  std::vector<std::string> known = {"steps", "reward"};
  for (const NamedValue& v : trial.scalars) {
    if (s.metric() == v.name) return absl::OkStatus();
    known.push_back(v.name);
  }
  return Invalid(
      field, absl::StrCat("unknown metric '", s.metric(), "' (", example.experiment(), " runs of ",
                          example.agent(), " report: ", absl::StrJoin(known, ", "), ")"));
}

// A MODULE_METRIC's metric and module: checked on one trial of `example`.
absl::Status CheckModuleMetric(const v1::Statistic& s, const v1::RunSpec& example,
                               const std::string& where) {
  const std::string field = where + ".statistic.metric";
  absl::StatusOr<std::unique_ptr<Run>> run = MakeRun(example);
  if (!run.ok()) return Invalid(field, std::string(run.status().message()));
  TrialMetrics trial;
  (*run)->RunTrial(&trial);
  std::vector<std::string> known;
  if (!trial.responsibility.empty()) known = {"responsibility", "likelihood"};
  for (const NamedValue& v :
       trial.module_scalars.empty() ? std::vector<NamedValue>{} : trial.module_scalars[0]) {
    known.push_back(v.name);
  }
  if (std::find(known.begin(), known.end(), s.metric()) == known.end()) {
    return Invalid(
        field,
        absl::StrCat(s.metric().empty() ? "missing" : "unknown module metric '" + s.metric() + "'",
                     " (", example.experiment(), " runs of ", example.agent(),
                     known.empty() ? " have no modules" : " report: ", absl::StrJoin(known, ", "),
                     ")"));
  }
  const int modules =
      static_cast<int>(std::max(trial.responsibility.size(), trial.module_scalars.size()));
  if (s.has_module() && (s.module() < 0 || s.module() >= modules)) {
    return Invalid(where + ".statistic.module",
                   absl::StrCat("must be in [0, ", modules - 1, "] (the runs have ", modules,
                                " modules), got ", s.module()));
  }
  return absl::OkStatus();
}

// A MODULE_METRIC on module_trials' columns reads every trial's module rows
// of its window: each run `arm` selects must keep them (its study's
// recording, runner/recording.h), else the claim is refused at planning
// rather than left with nothing to read.
absl::Status CheckKeepsModuleRows(const v1::Statistic& s, std::span<const ExpandedRun* const> arm,
                                  const std::string& where, const std::string& arm_name) {
  if (s.kind() != v1::Statistic::MODULE_METRIC) return absl::OkStatus();
  if (s.metric() != "responsibility" && s.metric() != "likelihood") {
    for (const ExpandedRun* run : arm) {
      if (KeepsModuleMetric(run->spec.recording(), s.metric())) continue;
      return Invalid(where + ".statistic.metric",
                     absl::StrCat("'", s.metric(), "' is a module metric that studies[", run->study,
                                  "].recording.module_metrics (",
                                  absl::StrJoin(run->spec.recording().module_metrics(), ", "),
                                  ") does not keep for the runs ", arm_name, " selects (",
                                  run->run_key, "); add it there"));
    }
    return absl::OkStatus();
  }
  for (const ExpandedRun* run : arm) {
    if (KeepsAllModuleRows(run->spec.recording())) continue;
    return Invalid(
        where + ".statistic.metric",
        absl::StrCat("'", s.metric(), "' is read from every trial's module rows, which studies[",
                     run->study, "].recording (module_trials ",
                     RecordingText(run->spec.recording()), ") does not keep for the runs ",
                     arm_name, " selects (", run->run_key,
                     "); record them with module_trials ALL, or state the claim on what the runs "
                     "keep (CHECK hunting-specialised reads the final window's reduction)"));
  }
  return absl::OkStatus();
}

// A claim on runs recorded as epochs (recording.trials EPOCHS) is decided
// from their epochs' sums: its statistic must be a mean of steps or rewards
// over whole epochs (FINAL and SUCCESS read the final window and
// TRIALS_TO_CRITERION 200-trial epochs, which a study's epoch fits or the
// study was refused: runner/sweep.cc), or a check that reads the final
// window's module reduction. Anything else (a window off the epochs, a
// per-trial scalar, a check of per-trial rows) is refused here, naming the
// study and the fix.
absl::Status CheckExactFromEpochs(const v1::Claim& claim, std::span<const ExpandedRun* const> arm,
                                  const std::string& where, const std::string& arm_name) {
  const v1::Statistic& s = claim.statistic();
  for (const ExpandedRun* run : arm) {
    const v1::Recording& recording = run->spec.recording();
    if (KeepsTrialRows(recording)) continue;
    const std::string study = absl::StrCat(
        "studies[", run->study, "].recording (trials EPOCHS, epoch ", recording.epoch(), ")");
    const std::string fix =
        absl::StrCat("; record the trials of the runs ", arm_name, " selects (", run->run_key,
                     ") with trials ALL, or state the claim on whole epochs");
    const int T = run->spec.trials();
    switch (s.kind()) {
      case v1::Statistic::TRIAL_METRIC: {
        // Exact from the epochs: steps (integers) always, reward while the
        // task's rewards are integers (its defaults); a fractional reward's
        // sums may round apart from the trials' in the last bits (README).
        if (s.metric() != "steps" && s.metric() != "reward") {
          return Invalid(where + ".statistic.metric",
                         absl::StrCat("claim '", claim.name(), "': '", s.metric(),
                                      "' is a per-trial value that ", study,
                                      " does not keep (it sums steps and rewards)", fix));
        }
        const int first = s.first_trial() > 0 ? s.first_trial() : FinalWindowFirst(T);
        const int last = s.last_trial() > 0 ? s.last_trial() : T;
        if (!OnEpochBoundaries(recording, first, last, T)) {
          return Invalid(where + ".statistic",
                         absl::StrCat("claim '", claim.name(), "': trials ", first, "..", last,
                                      " are not whole epochs of ", study,
                                      ", so their mean is not exact from the epochs", fix,
                                      " (an epoch that divides the window)"));
        }
        break;
      }
      case v1::Statistic::CHECK:
        if (s.check() != "hunting-specialised" && s.check() != "hunting-specialised-f90") {
          return Invalid(
              where + ".statistic.check",
              absl::StrCat("claim '", claim.name(), "': check '", s.check(),
                           "' reads per-trial rows, which ", study, " does not keep", fix));
        }
        break;
      case v1::Statistic::MODULE_METRIC:
        return Invalid(where + ".statistic", absl::StrCat("claim '", claim.name(),
                                                          "': a module metric is read from "
                                                          "per-trial rows, which ",
                                                          study, " does not keep", fix));
      default:  // FINAL, SUCCESS, TRIALS_TO_CRITERION: whole epochs (runner/sweep.cc)
        break;
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateClaims(const v1::Sweep& sweep, std::span<const ExpandedRun> runs) {
  if (sweep.has_claims_alpha() && !(sweep.claims_alpha() > 0 && sweep.claims_alpha() < 1)) {
    return Invalid("claims_alpha", absl::StrCat("must be in (0, 1), got ", sweep.claims_alpha()));
  }
  std::set<std::string> names;
  for (int i = 0; i < sweep.claims_size(); ++i) {
    const v1::Claim& claim = sweep.claims(i);
    const std::string where = absl::StrCat("claims[", i, "]");
    if (!ValidName(claim.name())) {
      return Invalid(where + ".name", "'" + claim.name() +
                                          "' is not a valid claim name ([A-Za-z0-9_.-], 1 to 64 "
                                          "characters)");
    }
    if (!names.insert(claim.name()).second) {
      return Invalid(where + ".name", "a second claim named '" + claim.name() + "'");
    }
    MMRL_ASSIGN_OR_RETURN(std::vector<const ExpandedRun*> a,
                          ArmRuns(claim.arm_a(), runs, where + ".arm_a"));
    const v1::RunSpec& example = a.front()->spec;
    MMRL_RETURN_IF_ERROR(CheckExactFromEpochs(claim, a, where, "arm_a"));
    MMRL_RETURN_IF_ERROR(CheckKeepsModuleRows(claim.statistic(), a, where, "arm_a"));
    if (claim.statistic().kind() == v1::Statistic::TRIAL_METRIC) {
      MMRL_RETURN_IF_ERROR(CheckMetric(claim.statistic(), example, where));
    }
    if (claim.statistic().kind() == v1::Statistic::MODULE_METRIC) {
      MMRL_RETURN_IF_ERROR(CheckModuleMetric(claim.statistic(), example, where));
    } else if (claim.statistic().has_module() || claim.statistic().module_reduce() != 0) {
      return Invalid(where + ".statistic.module",
                     "module and module_reduce belong to MODULE_METRIC only");
    }
    MMRL_ASSIGN_OR_RETURN(stats::Claim unused, ToStatsClaim(claim, example, where));
    (void)unused;
    int min_trials = example.trials();
    for (const ExpandedRun* run : a) min_trials = std::min(min_trials, run->spec.trials());
    if (IsTwoArm(claim.relation())) {
      if (!claim.has_arm_b()) {
        return Invalid(where + ".arm_b", absl::StrCat(v1::Claim::Relation_Name(claim.relation()),
                                                      " compares two arms: give arm_b"));
      }
      MMRL_ASSIGN_OR_RETURN(std::vector<const ExpandedRun*> b,
                            ArmRuns(claim.arm_b(), runs, where + ".arm_b"));
      MMRL_RETURN_IF_ERROR(CheckExactFromEpochs(claim, b, where, "arm_b"));
      MMRL_RETURN_IF_ERROR(CheckKeepsModuleRows(claim.statistic(), b, where, "arm_b"));
      if (b.front()->spec.experiment() != example.experiment()) {
        return Invalid(where + ".arm_b",
                       absl::StrCat("selects ", b.front()->spec.experiment(), " runs, arm_a ",
                                    example.experiment(), " runs: a claim compares one statistic"));
      }
      std::set<uint64_t> seeds_a;
      for (const ExpandedRun* run : a) seeds_a.insert(run->spec.seed());
      bool shared = false;
      for (const ExpandedRun* run : b) {
        shared = shared || seeds_a.count(run->spec.seed()) > 0;
        min_trials = std::min(min_trials, run->spec.trials());
      }
      if (!shared)
        return Invalid(where + ".arm_b", "shares no seed with arm_a (pairs are by seed)");
      if (a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin())) {
        return Invalid(where + ".arm_b", "selects the same runs as arm_a");
      }
    } else if (claim.has_arm_b()) {
      return Invalid(where + ".arm_b",
                     absl::StrCat(v1::Claim::Relation_Name(claim.relation()),
                                  " states one arm against a threshold: remove arm_b"));
    }
    const v1::Statistic& s = claim.statistic();
    if (s.has_within_trials() && s.within_trials() < 1) {
      return Invalid(where + ".statistic.within_trials",
                     absl::StrCat("must be >= 1, got ", s.within_trials()));
    }
    if (s.kind() == v1::Statistic::TRIAL_METRIC || s.kind() == v1::Statistic::MODULE_METRIC) {
      const int first =
          s.first_trial() > 0 ? s.first_trial() : min_trials - std::max(1, min_trials / 5) + 1;
      const int last = s.last_trial() > 0 ? s.last_trial() : min_trials;
      if (s.first_trial() < 0 || s.last_trial() < 0 || first > last) {
        return Invalid(where + ".statistic.first_trial",
                       absl::StrCat("the window ", first, "..", last, " is empty"));
      }
      if (last > min_trials) {
        return Invalid(where + ".statistic.last_trial",
                       absl::StrCat(last, " is beyond the selected runs' ", min_trials, " trials"));
      }
    } else if (!s.metric().empty() || s.first_trial() != 0 || s.last_trial() != 0) {
      return Invalid(where + ".statistic.metric",
                     "metric, first_trial and last_trial belong to TRIAL_METRIC and MODULE_METRIC "
                     "only");
    }
  }
  return absl::OkStatus();
}

}  // namespace mmrl::runner
