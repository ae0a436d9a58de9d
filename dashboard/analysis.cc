#include "dashboard/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/optimum.h"
#include "dashboard/claims_view.h"
#include "runner/config.h"
#include "runner/hunting_config.h"

namespace mmrl::dashboard {

std::string FormatValue(double v, int digits) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "never" : "-inf";
  return absl::StrFormat("%.*f", digits, v);
}

std::string FormatMeanInterval(const MeanInterval& m, int digits) {
  if (m.n == 0) return "no runs";
  if (m.n < 2) return absl::StrFormat("%s (n=1, no interval)", FormatValue(m.mean, digits));
  return absl::StrFormat("%s [%s, %s] (n=%d)", FormatValue(m.mean, digits),
                         FormatValue(m.lo, digits), FormatValue(m.hi, digits), m.n);
}

std::string GroupLabel(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  return absl::StrCat(group.agent, " ", group.label, group.sweep.empty() ? "" : " in ",
                      group.sweep);
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

Metric MetricOf(const std::string& experiment) {
  if (experiment == "hunting") return {"mean steps per trial", true};
  return {"mean reward per trial", false};
}

double FinalValue(const RunInfo& run, const RunAggregate& agg) {
  return run.experiment == "hunting" ? agg.final_steps : agg.final_reward;
}

bool IsOracleAgent(const std::string& agent) {
  return agent == "oracle-q" || agent == "mlqc-oracle" || agent == "mlqc-exact";
}

bool IsMmrlAgent(const std::string& agent) {
  return (agent == "mmrl" || agent.rfind("mlqc", 0) == 0) && !IsOracleAgent(agent);
}

const char* VerdictText(Verdict v) {
  switch (v) {
    case Verdict::kHeld:
      return "held";
    case Verdict::kNotHeld:
      return "did not hold";
    case Verdict::kNotRun:
      return "not run";
    case Verdict::kNotMeasurable:
      return "not measurable";
    case Verdict::kUndecided:
      return "undecided";
  }
  return "?";
}

double OptimumOf(const RunInfo& run) {
  if (run.experiment != "hunting") return kNaN;
  absl::StatusOr<v1::RunSpec> spec = runner::FromJson(run.config_json);
  if (!spec.ok() || !spec->has_hunting()) return kNaN;
  const hunting::HuntingOptions env = runner::FromProto(spec->hunting());
  if (!env.Validate().empty()) return kNaN;
  return hunting::ComputeOptimum(env).expected_steps;
}

std::vector<GroupStats> ComputeGroupStats(const ReportData& data) {
  std::vector<GroupStats> out;
  for (size_t g = 0; g < data.groups.size(); ++g) {
    const Group& group = data.groups[g];
    GroupStats s;
    s.group = static_cast<int>(g);
    std::vector<double> criterion;
    int spec_one_to_one = 0, spec_n = 0;
    for (int r : group.runs) {
      const RunInfo& run = data.runs[r];
      const RunAggregate& agg = data.aggregates[r];
      const double v = FinalValue(run, agg);
      if (!std::isnan(v)) s.finals.push_back(v);
      if (!std::isnan(agg.trials_to_criterion)) {
        criterion.push_back(agg.trials_to_criterion);
        if (std::isfinite(agg.trials_to_criterion)) ++s.criterion_reached;
      }
      if (agg.specialisation) {
        ++spec_n;
        spec_one_to_one += agg.specialisation->one_to_one ? 1 : 0;
      }
    }
    s.t = StudentTInterval(s.finals);
    s.bootstrap = BootstrapMeanInterval(s.finals);
    s.has_criterion = !criterion.empty();
    if (s.has_criterion) s.criterion = MedianWithInterval(criterion);
    s.n = static_cast<int>(group.runs.size());
    if (data.has_t_up && group.experiment != "hunting") {
      s.success_rule = "learned within 100 trials (3 consecutive trials with upright_time >= 10 s)";
      for (int r : group.runs) {
        s.success += data.aggregates[r].trials_to_criterion <= kLearnedWithinTrials ? 1 : 0;
      }
    } else if (group.experiment == "hunting") {
      s.success_rule = "final mean steps <= 6.0";
      for (int r : group.runs) s.success += data.aggregates[r].final_steps <= kHuntingSuccessSteps;
    } else {
      s.success_rule = "";
      s.n = 0;
    }
    if (s.n > 0) s.success_ci = WilsonInterval(s.success, s.n);
    if (spec_n > 0) {
      s.specialised = spec_one_to_one;
      s.spec_n = spec_n;
      s.spec_ci = WilsonInterval(spec_one_to_one, spec_n);
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::map<int64_t, double> FinalsBySeed(const ReportData& data, int group) {
  std::map<int64_t, double> out;
  for (int r : data.groups[group].runs) {
    const double v = FinalValue(data.runs[r], data.aggregates[r]);
    if (!std::isnan(v)) out.emplace(data.runs[r].seed, v);
  }
  return out;
}

std::string RankTest::Describe() const {
  if (paired) {
    return absl::StrFormat("Wilcoxon signed-rank, %d seed pairs: p = %.3g%s", signed_rank.n, p,
                           signed_rank.exact ? " (exact)" : " (normal)");
  }
  return absl::StrFormat("Mann-Whitney, n = %d, %d (unpaired): p = %.3g%s", mann_whitney.n1,
                         mann_whitney.n2, p, mann_whitney.exact ? " (exact)" : " (normal)");
}

RankTest CompareGroups(const ReportData& data, int x, int y) {
  const std::map<int64_t, double> fx = FinalsBySeed(data, x), fy = FinalsBySeed(data, y);
  std::vector<double> px, py;
  for (const auto& [seed, v] : fx) {
    auto it = fy.find(seed);
    if (it == fy.end()) continue;
    px.push_back(v);
    py.push_back(it->second);
  }
  RankTest t;
  if (static_cast<int>(px.size()) >= kMinPairs) {
    t.paired = true;
    t.signed_rank = WilcoxonSignedRank(px, py);
    t.p = t.signed_rank.p;
    t.a = t.signed_rank.a;
    return t;
  }
  std::vector<double> ax, ay;
  for (const auto& [seed, v] : fx) ax.push_back(v);
  for (const auto& [seed, v] : fy) ay.push_back(v);
  t.mann_whitney = MannWhitneyU(ax, ay);
  t.p = t.mann_whitney.p;
  t.a = t.mann_whitney.a;
  return t;
}

std::vector<Comparison> ComputeComparisons(const ReportData& data,
                                           const std::vector<GroupStats>& stats) {
  // The best configuration of each baseline agent per (sweep, environment,
  // trials): agents are compared only where they face the same task.
  std::map<std::tuple<std::string, std::string, int, std::string>, const GroupStats*> best;
  for (const GroupStats& b : stats) {
    const Group& bg = data.groups[b.group];
    // The oracles are yardsticks (told what the learners infer), not baselines.
    if (IsMmrlAgent(bg.agent) || IsOracleAgent(bg.agent) || b.finals.empty() ||
        bg.env_key.empty()) {
      continue;
    }
    const bool lower = MetricOf(bg.experiment).lower_is_better;
    const GroupStats*& slot = best[{bg.sweep, bg.env_key, bg.trials, bg.agent}];
    if (slot == nullptr || (lower ? b.t.mean < slot->t.mean : b.t.mean > slot->t.mean)) slot = &b;
  }
  std::vector<Comparison> out;
  for (const GroupStats& m : stats) {
    const Group& mg = data.groups[m.group];
    if (!IsMmrlAgent(mg.agent) || m.finals.empty() || mg.env_key.empty()) continue;
    const bool lower = MetricOf(mg.experiment).lower_is_better;
    for (const auto& [key, b] : best) {
      if (std::get<0>(key) != mg.sweep || std::get<1>(key) != mg.env_key ||
          std::get<2>(key) != mg.trials) {
        continue;
      }
      Comparison c;
      c.mmrl_group = m.group;
      c.baseline_group = b->group;
      c.test = CompareGroups(data, m.group, b->group);
      c.p_mmrl_better = lower ? 1.0 - c.test.a : c.test.a;
      out.push_back(c);
    }
  }
  return out;
}

const GroupStats* StatsOf(const std::vector<GroupStats>& stats, int group) {
  for (const GroupStats& s : stats) {
    if (s.group == group) return &s;
  }
  return nullptr;
}

}  // namespace mmrl::dashboard

namespace mmrl::dashboard {
namespace {

// The paper's sweeps in page order, with the figure their claims' rows show.
constexpr std::pair<const char*, const char*> kPaperSweeps[] = {
    {"figure2", "Fig. 2"},         {"figure3", "Fig. 3"}, {"figure4-6", "Figs. 5-6"},
    {"figure5-exact", "Fig. 5"},   {"figure7", "Fig. 7"}, {"figure7-b2", "Fig. 7 (b2)"},
    {"heldout-b2", "Fig. 7 (b2)"}, {"figure8", "Fig. 8"}, {"robustness", "robustness"},
};

std::string IntervalOf(const claims::ClaimResult& c) {
  if (!c.status.ok() || c.evaluation.seeds == 0) return "";
  const char* parameter = "";
  switch (c.stats_claim.method) {
    case stats::Method::kRate:
      parameter = "rate";
      break;
    case stats::Method::kBettingMean:
    case stats::Method::kEmpiricalBernsteinMean:
      parameter = "mean";
      break;
    case stats::Method::kSign:
      parameter = "P(A better)";
      break;
    case stats::Method::kMeanDifference:
      parameter = "mean A - B";
      break;
  }
  return absl::StrFormat("%s in [%.3g, %.3g] (%g%% anytime-valid)", parameter,
                         c.evaluation.interval.lo, c.evaluation.interval.hi,
                         100 * (1 - c.stats_claim.alpha));
}

}  // namespace

bool IsPaperSweep(const std::string& sweep) {
  for (const auto& [name, figure] : kPaperSweeps) {
    if (sweep == name) return true;
  }
  return false;
}

Verdict ScorecardVerdict(const claims::ClaimResult& c) {
  if (!c.status.ok()) {
    return c.status.code() == absl::StatusCode::kFailedPrecondition ? Verdict::kNotRun
                                                                    : Verdict::kNotMeasurable;
  }
  if (c.evaluation.seeds == 0) return Verdict::kNotMeasurable;
  switch (c.family_verdict) {
    case stats::Verdict::kHeld:
      return Verdict::kHeld;
    case stats::Verdict::kDidNotHold:
      return Verdict::kNotHeld;
    case stats::Verdict::kUndecided:
      return Verdict::kUndecided;
  }
  return Verdict::kUndecided;
}

std::vector<ClaimResult> ComputeScorecard(const ReportData& data,
                                          const std::vector<GroupStats>& stats) {
  std::vector<ClaimResult> out;
  bool any = false;
  for (const claims::SweepClaims& s : data.sweep_claims) any = any || IsPaperSweep(s.sweep);
  if (!any) return out;
  const std::vector<ClaimResult> sections = ComputeSectionRows(data, stats);
  std::map<std::string, const ClaimResult*> context;
  for (const ClaimResult& r : sections) {
    for (const std::string& k : r.keys) context.emplace(k, &r);
  }
  for (const auto& [name, figure] : kPaperSweeps) {
    for (const claims::SweepClaims& s : data.sweep_claims) {
      if (s.sweep != name) continue;
      for (const claims::ClaimResult& c : s.claims) {
        ClaimResult row;
        row.key = absl::StrCat(s.sweep, "/", c.claim.name());
        row.figure = figure;
        row.claim = c.claim.source();
        // Every claim of the paper's sweeps states its tier ("user" otherwise).
        row.tier = TierText(c.claim.tier());
        row.band = absl::StrCat(c.statistic_text, "; ", c.relation_text, " [", c.arms_text, "]");
        row.verdict = ScorecardVerdict(c);
        row.seeds = c.status.ok() ? c.evaluation.seeds : -1;
        row.interval = IntervalOf(c);
        if (!c.status.ok()) row.measured = std::string(c.status.message());
        auto it = context.find(row.key);
        if (it != context.end() && !it->second->measured.empty()) {
          absl::StrAppend(&row.measured, row.measured.empty() ? "" : "; ", it->second->measured);
        }
        out.push_back(std::move(row));
      }
    }
  }
  return out;
}

}  // namespace mmrl::dashboard
