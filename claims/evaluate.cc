#include "claims/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "base/status_macros.h"
#include "checks/spec8.h"
#include "claims/run_checks.h"
#include "google/protobuf/util/json_util.h"
#include "runner/claim_spec.h"
#include "runner/config.h"
#include "runner/recording.h"
#include "runner/sweep.h"

namespace mmrl::claims {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The first trial (1-based) of the final window: the last fifth.
int FinalFirst(int trials) { return trials - std::max(1, trials / 5) + 1; }

// The mean of values[first - 1 .. last - 1], NaN ones skipped; NaN if none.
double WindowMean(const std::vector<double>& values, int first, int last) {
  double sum = 0;
  int n = 0;
  for (int t = std::max(1, first); t <= last && t <= static_cast<int>(values.size()); ++t) {
    if (std::isnan(values[t - 1])) continue;
    sum += values[t - 1];
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

// The mean of `metric` ("steps" or "reward") over trials first..last of a
// run recorded as epochs: over the epochs inside the window (planning refused
// a window off their boundaries: runner/claim_spec.cc); NaN if none.
double EpochMean(const RunTrials& run, const std::string& metric, int first, int last) {
  int64_t n = 0, steps = 0;
  double reward = 0;
  for (const RunTrials::Epoch& e : run.epochs) {
    if (e.first < first || e.last > last) continue;
    if (metric == "steps") {
      n += e.trials;
      steps += e.steps;
    } else {
      n += e.reward_trials;
      reward += e.reward;
    }
  }
  if (n == 0) return kNaN;
  return metric == "steps" ? static_cast<double>(steps) / static_cast<double>(n)
                           : reward / static_cast<double>(n);
}

// The mean of the trials table's `metric` over trials first..last.
double Mean(const RunTrials& run, const std::string& metric, int first, int last) {
  if (!run.epochs.empty()) {
    return metric == "steps" || metric == "reward" ? EpochMean(run, metric, first, last) : kNaN;
  }
  if (metric == "steps") return WindowMean(run.steps, first, last);
  if (metric == "reward") return WindowMean(run.reward, first, last);
  if (metric == "upright_time") return WindowMean(run.upright, first, last);
  return kNaN;
}

double Final(const RunTrials& run) {
  const int T = run.count();
  if (T == 0) return kNaN;
  return Mean(run, run.experiment == "hunting" ? "steps" : "reward", FinalFirst(T), T);
}

double TrialsToCriterion(const RunTrials& run) {
  const int T = run.count();
  if (run.experiment == "hunting") {
    // Full epochs only, as dashboard/report_data.cc's FinishAggregate.
    for (int b = 0; (b + 1) * kHuntingEpoch <= T; ++b) {
      if (Mean(run, "steps", b * kHuntingEpoch + 1, (b + 1) * kHuntingEpoch) <=
          kHuntingCriterionSteps) {
        return (b + 1) * kHuntingEpoch;
      }
    }
    return kInf;
  }
  if (run.upright.empty()) return kNaN;
  return checks::LearningTrial(run.upright);  // SPEC 8, Fig. 7: L (+inf if never)
}

std::string Number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

std::string StatisticText(const v1::Statistic& s, const std::string& experiment) {
  const bool hunting = experiment == "hunting";
  switch (s.kind()) {
    case v1::Statistic::FINAL:
      return absl::StrCat("final mean ", hunting ? "steps" : "reward",
                          " (last fifth of the trials)");
    case v1::Statistic::SUCCESS:
      return hunting ? absl::StrCat("success: final mean steps <= ",
                                    Number(s.has_success_steps() ? s.success_steps()
                                                                 : runner::kDefaultSuccessSteps))
                     : absl::StrCat("success: learned within ",
                                    s.has_within_trials() ? s.within_trials()
                                                          : runner::kDefaultLearnedWithin,
                                    " trials (SPEC 8's L)");
    case v1::Statistic::TRIALS_TO_CRITERION:
      return hunting ? "trials to criterion (first 200-trial epoch with mean steps <= 10)"
                     : "trials to criterion (SPEC 8's L: 3 trials upright >= 10 s)";
    case v1::Statistic::CHECK: {
      const runner::RunCheckInfo* check = runner::FindRunCheck(s.check());
      return absl::StrCat("check ", s.check(), check != nullptr ? ": " : "",
                          check != nullptr ? check->text : "");
    }
    case v1::Statistic::TRIAL_METRIC:
    case v1::Statistic::MODULE_METRIC: {
      const std::string first = s.first_trial() > 0 ? absl::StrCat(s.first_trial()) : "last fifth";
      const std::string last = s.last_trial() > 0 ? absl::StrCat(s.last_trial()) : "end";
      std::string what = s.metric();
      if (s.kind() == v1::Statistic::MODULE_METRIC) {
        what = s.has_module()
                   ? absl::StrCat(s.metric(), " of module ", s.module())
                   : absl::StrCat(
                         absl::AsciiStrToLower(v1::Statistic::ModuleReduce_Name(s.module_reduce())),
                         " over the modules of ", s.metric());
      }
      return absl::StrCat("mean ", what, " over trials ", first, "..", last);
    }
    default:
      return "?";
  }
}

std::string RelationText(const v1::Claim& c, const stats::Claim& sc) {
  const std::string a =
      c.has_a_scale() ? absl::StrCat(Number(c.a_scale()), " x A") : std::string("A");
  switch (c.relation()) {
    case v1::Claim::AT_LEAST:
      return absl::StrCat(sc.method == stats::Method::kRate ? "rate" : "mean",
                          " >= ", Number(c.threshold()));
    case v1::Claim::AT_MOST:
      return absl::StrCat(sc.method == stats::Method::kRate ? "rate" : "mean",
                          " <= ", Number(c.threshold()));
    case v1::Claim::BETTER:
      return absl::StrCat(a, " better than B (paired by seed: P(", a, " better | no tie) > 1/2)");
    case v1::Claim::NOT_BETTER:
      return absl::StrCat(a, " not better than B (paired by seed: P(", a,
                          " better | no tie) <= 1/2)");
    case v1::Claim::REACHES_CRITERION_BEFORE:
      return absl::StrCat(a, " reaches the criterion before B (paired by seed: P(", a,
                          " sooner | no tie) > 1/2)");
    case v1::Claim::NOT_WORSE:
      return absl::StrCat("A not worse than B by ", Number(c.margin()),
                          " (paired mean difference, better-oriented, > -margin)");
    case v1::Claim::EQUIVALENT:
      return absl::StrCat("A equivalent to B within ", Number(c.margin()),
                          " (|paired mean difference| < margin)");
    default:
      return "?";
  }
}

// A metric read from trial_metrics rather than from a column of trials.
bool IsTrialMetric(const std::string& metric) {
  return !metric.empty() && metric != "steps" && metric != "reward" && metric != "upright_time";
}

// Reads the trials (and the trial_metrics `metric`, if one) of a run.
absl::StatusOr<RunTrials> ReadRun(store::ResultsReader& reader, const store::DoneRunRow& row,
                                  const v1::RunSpec& spec, const v1::Statistic& statistic) {
  const std::string& metric = statistic.metric();
  RunTrials run;
  run.experiment = row.experiment;
  if (!runner::KeepsTrialRows(spec.recording())) {
    // Recorded as epochs: the sums of each epoch over its conditions; the
    // claims planning let through need nothing else (runner/claim_spec.cc).
    MMRL_ASSIGN_OR_RETURN(const std::vector<store::TrialEpochRow> rows,
                          reader.TrialEpochs(row.run_id));
    for (const store::TrialEpochRow& e : rows) {
      if (run.epochs.empty() || run.epochs.back().first != e.first_trial) {
        run.epochs.push_back({e.first_trial, e.last_trial});
      }
      RunTrials::Epoch& epoch = run.epochs.back();
      epoch.trials += e.trials;
      epoch.steps += e.steps;
      epoch.reward += e.reward.value_or(0.0);
      epoch.reward_trials += e.reward.has_value() ? e.reward_trials : 0;
    }
    if (run.count() != row.trials) {
      return absl::DataLossError(absl::StrCat("run ", row.run_id, " ('", row.run_key,
                                              "') was recorded as epochs but its trial_epochs "
                                              "rows end at trial ",
                                              run.count(), " of ", row.trials));
    }
    return run;
  }
  const size_t T = static_cast<size_t>(std::max(row.trials, 0));
  run.steps.assign(T, kNaN);
  run.reward.assign(T, kNaN);
  run.upright.assign(T, kNaN);
  run.condition.assign(T, -1);
  MMRL_RETURN_IF_ERROR(reader.ForEachTrial(row.run_id, [&](const store::TrialRow& t) {
    if (t.trial() < 1 || static_cast<size_t>(t.trial()) > T) return;
    run.steps[t.trial() - 1] = t.steps();
    run.reward[t.trial() - 1] = t.reward().value_or(kNaN);
    run.upright[t.trial() - 1] = t.upright().value_or(kNaN);
    run.condition[t.trial() - 1] = t.condition();
  }));
  if (!reader.layout().has_trial_scalar[store::TrialScalar("upright_time")]) run.upright.clear();
  if (statistic.kind() == v1::Statistic::MODULE_METRIC) {
    std::vector<std::vector<double>>& values = run.module_metrics[metric];
    values.assign(T, {});
    MMRL_RETURN_IF_ERROR(reader.ForEachModuleValue(
        row.run_id, metric, [&](int trial, int module, std::optional<double> value) {
          // A run has at most a few hundred modules (codec.h bounds the names).
          if (trial < 1 || static_cast<size_t>(trial) > T || module < 0 || module >= 4096) return;
          std::vector<double>& m = values[trial - 1];
          if (m.size() <= static_cast<size_t>(module)) m.resize(module + 1, kNaN);
          m[module] = value.value_or(kNaN);
        }));
    return run;
  }
  if (IsTrialMetric(metric)) {
    std::vector<double>& values = run.metrics[metric];
    values.assign(T, kNaN);
    MMRL_RETURN_IF_ERROR(reader.ForEachTrialMetric(
        row.run_id, {metric}, [&](const store::ResultsReader::TrialMetricRow& m) {
          if (m.trial >= 1 && static_cast<size_t>(m.trial) <= T) values[m.trial - 1] = m.value;
        }));
  }
  return run;
}

struct SelectedRun {
  const store::DoneRunRow* row;
  const v1::RunSpec* spec;  // in the DecisionCache
};

// The done runs an arm selects, by seed (the first of a seed if several).
std::map<int64_t, const SelectedRun*> ArmBySeed(const v1::ArmSelector& selector,
                                                const std::vector<SelectedRun>& runs) {
  std::map<int64_t, const SelectedRun*> out;
  for (const SelectedRun& run : runs) {
    absl::StatusOr<bool> selected = runner::Selects(selector, *run.spec, "arm");
    if (selected.ok() && *selected) out.emplace(run.row->seed, &run);
  }
  return out;
}

// What the claims of one evaluation share: a run's trials are read once per
// kind of extra rows its statistics need (not once per claim: figure2's 9
// claims read each of its runs once). Lives for one EvaluateSweepClaims; the
// statistics computed from them outlive it, in the DecisionCache.
struct TrialsCache {
  // (run id, what ReadRun reads besides the trials: "" or the metric)
  std::map<std::pair<int64_t, std::string>, RunTrials> trials;
};

// The part of a statistic that decides what ReadRun reads.
std::string ReadKey(const v1::Statistic& s) {
  const std::string& m = s.metric();
  if (s.kind() == v1::Statistic::MODULE_METRIC) return "module:" + m;
  if (IsTrialMetric(m)) return "trial:" + m;
  return "";
}

// Decides one claim on the done runs; `cache` holds the trials read so far,
// `values` the statistics computed so far.
ClaimResult Decide(store::ResultsReader& reader, const v1::Claim& claim,
                   const std::vector<SelectedRun>& runs, const std::string& where,
                   TrialsCache* cache, DecisionCache::Values* values) {
  ClaimResult r;
  r.claim = claim;
  const bool two = runner::IsTwoArm(claim.relation());
  r.arms_text =
      two ? absl::StrCat("A: ", SelectorText(claim.arm_a()), " vs B: ", SelectorText(claim.arm_b()))
          : SelectorText(claim.arm_a());
  const std::map<int64_t, const SelectedRun*> a = ArmBySeed(claim.arm_a(), runs);
  const std::map<int64_t, const SelectedRun*> b =
      two ? ArmBySeed(claim.arm_b(), runs) : std::map<int64_t, const SelectedRun*>{};
  const std::string experiment = a.empty() ? "" : a.begin()->second->spec->experiment();
  r.statistic_text = StatisticText(claim.statistic(), experiment);
  if (a.empty()) {
    r.status = absl::FailedPreconditionError(
        absl::StrCat(where, ".arm_a: no done run of the sweep selected yet"));
    return r;
  }
  absl::StatusOr<stats::Claim> sc = runner::ToStatsClaim(claim, *a.begin()->second->spec, where);
  if (!sc.ok()) {
    r.status = sc.status();
    return r;
  }
  r.stats_claim = *sc;
  r.relation_text = RelationText(claim, *sc);
  absl::StatusOr<stats::ClaimTracker> tracker = stats::ClaimTracker::Create(*sc);
  if (!tracker.ok()) {
    r.status = tracker.status();
    return r;
  }
  const std::string statistic_key = claim.statistic().SerializeAsString();
  const std::string read_key = ReadKey(claim.statistic());
  auto statistic = [&](const SelectedRun& run) -> absl::StatusOr<double> {
    const int64_t id = run.row->run_id;
    if (auto it = values->find({id, statistic_key}); it != values->end()) return it->second;
    auto held = cache->trials.find({id, read_key});
    if (held == cache->trials.end()) {
      MMRL_ASSIGN_OR_RETURN(RunTrials read,
                            ReadRun(reader, *run.row, *run.spec, claim.statistic()));
      held = cache->trials.emplace(std::make_pair(id, read_key), std::move(read)).first;
    }
    const RunTrials& trials = held->second;
    double value = 0;
    if (claim.statistic().kind() == v1::Statistic::CHECK) {
      MMRL_ASSIGN_OR_RETURN(
          value, RunCheckValue(claim.statistic().check(), reader, *run.row, *run.spec, trials));
    } else {
      value = RunStatistic(claim.statistic(), trials);
    }
    values->emplace(std::make_pair(id, statistic_key), value);
    return value;
  };
  const double a_scale = runner::AScale(claim);
  // Seed order: a std::map iterates its seeds ascending.
  for (const auto& [seed, run_a] : a) {
    const SelectedRun* run_b = nullptr;
    if (two) {
      auto it = b.find(seed);
      if (it == b.end()) {
        ++r.missing;
        continue;
      }
      run_b = it->second;
    }
    absl::StatusOr<double> va = statistic(*run_a);
    if (!va.ok()) {
      r.status = va.status();
      return r;
    }
    double vb = 0;
    if (run_b != nullptr) {
      absl::StatusOr<double> s = statistic(*run_b);
      if (!s.ok()) {
        r.status = s.status();
        return r;
      }
      vb = *s;
    }
    if (std::isnan(*va) || std::isnan(vb)) {
      ++r.missing;
      continue;
    }
    const absl::Status added = two ? tracker->AddPair(a_scale * *va, vb) : tracker->Add(*va);
    if (!added.ok()) {
      r.status = absl::InvalidArgumentError(
          absl::StrCat(where, ": seed ", seed, " ('", run_a->row->run_key, "'): ", added.message(),
                       " (widen statistic.lo / statistic.hi)"));
      return r;
    }
    const stats::Evaluation now = tracker->Evaluate();
    r.history.push_back(
        {.seed = seed, .seeds = now.seeds, .interval = now.interval, .verdict = now.verdict});
    r.seeds.push_back(seed);
    r.a_values.push_back(two ? a_scale * *va : *va);
    if (two) r.b_values.push_back(vb);
  }
  if (two) {
    for (const auto& [seed, run_b] : b) r.missing += a.count(seed) == 0 ? 1 : 0;
  }
  r.evaluation = tracker->Evaluate();
  r.own_verdict = r.evaluation.verdict;
  return r;
}

}  // namespace

double RunStatistic(const v1::Statistic& s, const RunTrials& run) {
  const int T = run.count();
  switch (s.kind()) {
    case v1::Statistic::FINAL:
      return Final(run);
    case v1::Statistic::SUCCESS: {
      if (run.experiment == "hunting") {
        const double f = Final(run);
        if (std::isnan(f)) return kNaN;
        return f <= (s.has_success_steps() ? s.success_steps() : runner::kDefaultSuccessSteps)
                   ? 1.0
                   : 0.0;
      }
      const double L = TrialsToCriterion(run);
      if (std::isnan(L)) return kNaN;
      return L <= (s.has_within_trials() ? s.within_trials() : runner::kDefaultLearnedWithin) ? 1.0
                                                                                              : 0.0;
    }
    case v1::Statistic::TRIALS_TO_CRITERION:
      return TrialsToCriterion(run);
    case v1::Statistic::TRIAL_METRIC: {
      const int first = s.first_trial() > 0 ? s.first_trial() : FinalFirst(T);
      const int last = s.last_trial() > 0 ? s.last_trial() : T;
      if (s.metric() == "steps" || s.metric() == "reward" || s.metric() == "upright_time") {
        return Mean(run, s.metric(), first, last);
      }
      auto it = run.metrics.find(s.metric());
      return it == run.metrics.end() ? kNaN : WindowMean(it->second, first, last);
    }
    case v1::Statistic::MODULE_METRIC: {
      auto it = run.module_metrics.find(s.metric());
      if (it == run.module_metrics.end()) return kNaN;
      const int trials = static_cast<int>(it->second.size());
      // Per trial: the modules' values reduced (NaNs skipped; NaN if none).
      std::vector<double> per_trial(it->second.size(), kNaN);
      for (size_t t = 0; t < it->second.size(); ++t) {
        const std::vector<double>& m = it->second[t];
        if (s.has_module()) {
          if (static_cast<size_t>(s.module()) < m.size()) per_trial[t] = m[s.module()];
          continue;
        }
        double acc = kNaN;
        int n = 0;
        for (double v : m) {
          if (std::isnan(v)) continue;
          if (n++ == 0) {
            acc = v;
          } else if (s.module_reduce() == v1::Statistic::MIN) {
            acc = std::min(acc, v);
          } else if (s.module_reduce() == v1::Statistic::MAX) {
            acc = std::max(acc, v);
          } else {
            acc += v;
          }
        }
        per_trial[t] = s.module_reduce() == v1::Statistic::MEAN && n > 0 ? acc / n : acc;
      }
      const int first = s.first_trial() > 0 ? s.first_trial() : FinalFirst(trials);
      const int last = s.last_trial() > 0 ? s.last_trial() : trials;
      return WindowMean(per_trial, first, last);
    }
    default:
      return kNaN;
  }
}

const absl::StatusOr<v1::RunSpec>& DecisionCache::Parse(const std::string& config_json) {
  auto it = by_json_.find(config_json);
  if (it == by_json_.end()) it = by_json_.emplace(config_json, runner::FromJson(config_json)).first;
  return it->second;
}

void DecisionCache::Prime(const std::string& config_json, const v1::RunSpec& spec) {
  by_json_.try_emplace(config_json, spec);
}

absl::StatusOr<std::optional<SweepClaims>> EvaluateSweepClaims(store::ResultsReader& reader,
                                                               const std::string& sweep,
                                                               DecisionCache* cache) {
  MMRL_ASSIGN_OR_RETURN(std::optional<std::string> spec_json, reader.SweepSpec(sweep));
  if (!spec_json) {
    return absl::NotFoundError(absl::StrCat("no sweep '", sweep, "' in this database"));
  }
  // A stored spec may come from another build: fields this one does not know
  // are ignored (they cannot be claims it could decide).
  absl::StatusOr<v1::Sweep> spec = v1::Sweep();
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = true;
  if (const auto parsed = google::protobuf::util::JsonStringToMessage(*spec_json, &*spec, options);
      !parsed.ok()) {
    return absl::DataLossError(absl::StrCat("sweep '", sweep, "': its stored specification does ",
                                            "not parse: ", parsed.message().as_string()));
  }
  if (spec->claims().empty()) return std::optional<SweepClaims>();
  SweepClaims out;
  out.sweep = sweep;
  out.family_alpha = spec->has_claims_alpha() ? spec->claims_alpha() : runner::kDefaultClaimAlpha;
  MMRL_ASSIGN_OR_RETURN(out.runs_not_done, reader.CountRunsNotDone(sweep));
  MMRL_ASSIGN_OR_RETURN(std::vector<store::DoneRunRow> rows, reader.DoneRuns(sweep));
  std::vector<SelectedRun> runs;
  runs.reserve(rows.size());
  DecisionCache this_call;
  if (cache == nullptr) cache = &this_call;
  for (const store::DoneRunRow& row : rows) {
    const absl::StatusOr<v1::RunSpec>& run_spec = cache->Parse(row.config_json);
    if (!run_spec.ok()) continue;  // not selectable: an arm selects by configuration
    runs.push_back({&row, &*run_spec});
  }
  TrialsCache trials;
  for (int i = 0; i < spec->claims_size(); ++i) {
    out.claims.push_back(Decide(reader, spec->claims(i), runs, absl::StrCat("claims[", i, "]"),
                                &trials, &cache->values_));
  }
  // Family-wise: Holm over the claims that could be decided.
  std::vector<stats::Evaluation> evaluations;
  std::vector<size_t> index;
  for (size_t i = 0; i < out.claims.size(); ++i) {
    if (!out.claims[i].status.ok()) continue;
    evaluations.push_back(out.claims[i].evaluation);
    index.push_back(i);
  }
  const std::vector<stats::Verdict> family = stats::FamilyVerdicts(evaluations, out.family_alpha);
  for (size_t k = 0; k < index.size(); ++k) out.claims[index[k]].family_verdict = family[k];
  return std::optional<SweepClaims>(std::move(out));
}

absl::StatusOr<std::vector<SweepClaims>> EvaluateStoreClaims(
    store::ResultsReader& reader, const std::optional<std::string>& sweep) {
  MMRL_ASSIGN_OR_RETURN(std::vector<std::string> names, reader.SweepNames(sweep));
  if (sweep && names.empty()) {
    return absl::NotFoundError(absl::StrCat("no sweep '", *sweep, "' in this database"));
  }
  std::vector<SweepClaims> out;
  for (const std::string& name : names) {
    absl::StatusOr<std::optional<SweepClaims>> claims = EvaluateSweepClaims(reader, name);
    if (!claims.ok() && claims.status().code() == absl::StatusCode::kDataLoss) continue;
    if (!claims.ok()) return claims.status();
    if (*claims) out.push_back(**std::move(claims));
  }
  return out;
}

std::vector<double> DecisionBoundaries(const stats::Claim& c) {
  switch (c.relation) {
    case stats::Relation::kAtLeast:
    case stats::Relation::kAtMost:
      return {c.threshold};
    case stats::Relation::kNotWorse:
      return {-c.margin};
    case stats::Relation::kEquivalent:
      return {-c.margin, c.margin};
    case stats::Relation::kBetter:
    default:  // kBetter and any one-sided relation on the same parameter: q vs 1/2, d vs 0
      return {c.method == stats::Method::kSign ? 0.5 : 0.0};
  }
}

std::string ParameterText(const stats::Claim& c) {
  switch (c.method) {
    case stats::Method::kRate:
      return "rate";
    case stats::Method::kBettingMean:
    case stats::Method::kEmpiricalBernsteinMean:
      return "mean";
    case stats::Method::kSign:
      return "q = P(A better | no tie)";
    case stats::Method::kMeanDifference:
      // Better-oriented (stats/paired.h): > 0 when A is better.
      return c.higher_is_better ? "mean of A - B" : "mean of B - A (lower is better)";
  }
  return "?";
}

std::string VerdictText(stats::Verdict verdict, int64_t seeds) {
  if (verdict == stats::Verdict::kUndecided) return absl::StrCat("undecided at ", seeds, " seeds");
  return stats::VerdictName(verdict);
}

std::string SelectorText(const v1::ArmSelector& selector) {
  std::vector<std::string> parts;
  if (!selector.experiment().empty()) parts.push_back("experiment=" + selector.experiment());
  if (!selector.agent().empty()) parts.push_back("agent=" + selector.agent());
  const std::map<std::string, google::protobuf::Value> sorted(selector.where().begin(),
                                                              selector.where().end());
  for (const auto& [key, value] : sorted) {
    std::string text;
    switch (value.kind_case()) {
      case google::protobuf::Value::kNumberValue:
        text = Number(value.number_value());
        break;
      case google::protobuf::Value::kStringValue:
        text = value.string_value();
        break;
      case google::protobuf::Value::kBoolValue:
        text = value.bool_value() ? "true" : "false";
        break;
      default:
        text = "?";
    }
    parts.push_back(key + "=" + text);
  }
  return parts.empty() ? "every run" : absl::StrJoin(parts, " ");
}

absl::StatusOr<RunTrials> ReadRunTrials(store::ResultsReader& reader, const store::DoneRunRow& row,
                                        const v1::RunSpec& spec, const v1::Statistic& statistic) {
  return ReadRun(reader, row, spec, statistic);
}

}  // namespace mmrl::claims
