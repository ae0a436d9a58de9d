#include "dashboard/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "absl/strings/str_format.h"
#include "checks/spec8.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/optimum.h"
#include "dashboard/pendulum_analysis.h"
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

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

std::string MeanCi(const GroupStats& s, int digits = 2) { return FormatMeanInterval(s.t, digits); }

const GroupStats* StatsOf(const std::vector<GroupStats>& stats, int group) {
  for (const GroupStats& s : stats) {
    if (s.group == group) return &s;
  }
  return nullptr;
}

// Mean over a group's runs of one bin of the learning curve.
double MeanOfBin(const ReportData& data, int group, int bin, int* n) {
  double sum = 0;
  *n = 0;
  for (int r : data.groups[group].runs) {
    const RunAggregate& a = data.aggregates[r];
    if (bin < static_cast<int>(a.bin_steps.size()) && !std::isnan(a.bin_steps[bin])) {
      sum += a.bin_steps[bin];
      ++*n;
    }
  }
  return *n > 0 ? sum / *n : kNaN;
}

}  // namespace

Metric MetricOf(const std::string& experiment) {
  if (experiment == "hunting") return {"mean steps per trial", true};
  return {"mean reward per trial", false};
}

double FinalValue(const RunInfo& run, const RunAggregate& agg) {
  return run.experiment == "hunting" ? agg.final_steps : agg.final_reward;
}

bool IsMmrlAgent(const std::string& agent) {
  return agent == "mmrl" || agent.rfind("mlqc", 0) == 0;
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
    if (IsMmrlAgent(bg.agent) || b.finals.empty() || bg.env_key.empty()) continue;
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

Figure2Groups PickFigure2Groups(const ReportData& data) {
  Figure2Groups f;
  auto better = [&](int a, int b) {  // is group a a better pick than b?
    if (b < 0) return true;
    const Group &ga = data.groups[a], &gb = data.groups[b];
    if (ga.runs.size() != gb.runs.size()) return ga.runs.size() > gb.runs.size();
    if ((ga.trials == 5000) != (gb.trials == 5000)) return ga.trials == 5000;
    return ga.trials > gb.trials;
  };
  for (size_t g = 0; g < data.groups.size(); ++g) {
    const Group& group = data.groups[g];
    if (group.experiment != "hunting" || !group.is_default) continue;
    int* slot = group.agent == "flat-q" ? &f.flat_q
                : group.agent == "cql"  ? &f.cql
                : group.agent == "mmrl" ? &f.mmrl
                                        : nullptr;
    if (slot != nullptr && better(static_cast<int>(g), *slot)) *slot = static_cast<int>(g);
  }
  return f;
}

Figure3Check CheckFigure3(const ReportData& data) {
  Figure3Check c;
  if (data.fig3_run < 0) return c;
  const RunAggregate& agg = data.aggregates[data.fig3_run];
  if (!agg.specialisation) return c;
  const hunting::Specialisation& s = *agg.specialisation;
  std::map<int, const SnapshotArray*> value, prediction;
  for (const SnapshotArray& a : data.fig3) {
    if (a.values.size() != static_cast<size_t>(hunting::kCells)) continue;
    if (a.kind == "value") value[a.module] = &a;
    if (a.kind == "prediction") prediction[a.module] = &a;
  }
  if (static_cast<int>(prediction.size()) != s.modules ||
      static_cast<int>(value.size()) != s.modules)
    return c;
  c.available = true;
  for (int i = 0; i < s.modules; ++i) {
    const int kind = s.kind_of_module[i];
    const checks::PredictionPeak peak = checks::CheckPredictionMap(kind, prediction[i]->values);
    c.kind_of_module.push_back(kind);
    c.prediction_peak.push_back(peak.cell);
    c.peak_mass.push_back(peak.mass);
    c.peak_ok.push_back(peak.ok());
    const checks::ValueTop5 top = checks::CheckValueMap(kind, value[i]->values);
    c.value_top5.push_back(top.one_step);
    c.value_ok.push_back(top.ok());
  }
  return c;
}

std::vector<ClaimResult> ComputeScorecard(const ReportData& data,
                                          const std::vector<GroupStats>& stats) {
  std::vector<ClaimResult> out;
  const Figure2Groups f2 = PickFigure2Groups(data);
  const GroupStats* mmrl = f2.mmrl >= 0 ? StatsOf(stats, f2.mmrl) : nullptr;
  const GroupStats* flat = f2.flat_q >= 0 ? StatsOf(stats, f2.flat_q) : nullptr;
  const GroupStats* cql = f2.cql >= 0 ? StatsOf(stats, f2.cql) : nullptr;
  auto verdict = [](bool ok) { return ok ? Verdict::kHeld : Verdict::kNotHeld; };
  auto usable = [](const GroupStats* s) { return s != nullptr && s->t.n > 0; };

  {
    ClaimResult c{"Fig. 2",
                  "MMRL learns to catch the prey in close to the minimal number of steps.",
                  "optimum <= F_MMRL <= 6.0 (F: mean steps over the last fifth of the trials)", "",
                  Verdict::kNotRun};
    if (usable(mmrl)) {
      const double opt = OptimumOf(data.runs[data.groups[f2.mmrl].runs.front()]);
      c.measured = absl::StrFormat("F_MMRL = %s; optimum %s", MeanCi(*mmrl), Fmt(opt, 4));
      c.band = absl::StrFormat("%s <= F_MMRL <= 6.0 (F: mean steps over trials %d-%d)", Fmt(opt, 2),
                               data.aggregates[data.groups[f2.mmrl].runs.front()].final_first,
                               data.groups[f2.mmrl].trials);
      c.verdict = verdict(mmrl->t.mean >= opt - 1e-9 && mmrl->t.mean <= 6.0);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 2",
                  "MMRL learns fast: its curve drops within the first few hundred trials.",
                  "epoch 2 (trials 201-400) mean steps <= 10", "", Verdict::kNotRun};
    if (usable(mmrl) && data.groups[f2.mmrl].trials >= 2 * kHuntingEpoch) {
      int n = 0;
      const double e2 = MeanOfBin(data, f2.mmrl, 1, &n);
      c.measured = absl::StrFormat("epoch 2 mean = %s (n=%d)", Fmt(e2, 2), n);
      c.verdict = verdict(e2 <= 10);
    }
    out.push_back(c);
  }
  for (const auto& [base, name] : {std::make_pair(flat, "flat Q"), std::make_pair(cql, "CQ-L")}) {
    ClaimResult c{
        "Fig. 2", absl::StrFormat("%s stays far from the optimum, well above MMRL.", name),
        absl::StrFormat("F_%s >= 2 F_MMRL", std::string(name) == "flat Q" ? "flatQ" : "CQL"), "",
        Verdict::kNotRun};
    if (usable(mmrl) && usable(base)) {
      c.measured = absl::StrFormat("F = %s vs F_MMRL = %s; ratio %s", MeanCi(*base),
                                   Fmt(mmrl->t.mean, 2), Fmt(base->t.mean / mmrl->t.mean, 2));
      c.verdict = verdict(base->t.mean >= 2 * mmrl->t.mean);
    }
    out.push_back(c);
  }
  {
    // SPEC 8 (revised): a ratio band cannot show "not significantly better";
    // the verdict is the two-sided rank test at the study's seeds.
    ClaimResult c{"Fig. 2", "CQ-L is not significantly better than flat Q-learning.",
                  "two-sided rank test of the per-seed F, paired by seed where the seeds match "
                  "(Wilcoxon 1945 signed-rank; else Mann-Whitney 1947): held only if p >= 0.05",
                  "", Verdict::kNotRun};
    if (usable(flat) && usable(cql)) {
      const RankTest t = CompareGroups(data, f2.cql, f2.flat_q);
      c.measured = absl::StrFormat("%s; F_CQL %s F_flatQ on %.0f%% of %s", t.Describe(),
                                   t.a < 0.5 ? "<" : ">=", 100 * (t.a < 0.5 ? 1 - t.a : t.a),
                                   t.paired ? "seeds" : "run pairs");
      c.verdict = std::isnan(t.p) ? Verdict::kNotMeasurable : verdict(t.p >= 0.05);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 2", "CQ-L and flat Q-learning perform on the same order.",
                  "0.5 <= F_CQL / F_flatQ <= 1.5 (\"same order of magnitude\")", "",
                  Verdict::kNotRun};
    if (usable(flat) && usable(cql)) {
      const double ratio = cql->t.mean / flat->t.mean;
      c.measured = absl::StrFormat("ratio %s (F_CQL = %s, F_flatQ = %s)", Fmt(ratio, 2),
                                   Fmt(cql->t.mean, 2), Fmt(flat->t.mean, 2));
      c.verdict = verdict(ratio >= 0.5 && ratio <= 1.5);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Sec. 4.1", "The four MMRL modules specialise one-to-one in the four prey kinds.",
                  ">= 80% of MMRL runs one-to-one (SPEC 8: 8/10)", "", Verdict::kNotRun};
    if (usable(mmrl) && mmrl->spec_n > 0) {
      c.measured =
          absl::StrFormat("%d/%d runs one-to-one (Wilson 95%% [%s, %s])", mmrl->specialised,
                          mmrl->spec_n, Fmt(mmrl->spec_ci.lo, 2), Fmt(mmrl->spec_ci.hi, 2));
      c.verdict = verdict(mmrl->specialised >= 0.8 * mmrl->spec_n);
    }
    out.push_back(c);
  }
  const Figure3Check f3 = CheckFigure3(data);
  {
    ClaimResult c{"Fig. 3b",
                  "Each module's prediction model F_i(.|(2,1), stay) puts the prey one "
                  "diagonal step along its own kind.",
                  "every module: argmax at (2,1) + p_i with probability >= 0.9", "",
                  Verdict::kNotRun};
    if (f3.available) {
      int ok = 0;
      std::string masses;
      for (size_t i = 0; i < f3.peak_ok.size(); ++i) {
        ok += f3.peak_ok[i] ? 1 : 0;
        masses += absl::StrFormat("%s%s %.2f", i ? ", " : "",
                                  hunting::kPreyNames[f3.kind_of_module[i]], f3.peak_mass[i]);
      }
      c.measured = absl::StrFormat("%d/%d modules (peak mass: %s), run seed %d after trial %d", ok,
                                   f3.peak_ok.size(), masses, data.runs[data.fig3_run].seed,
                                   data.fig3_trial);
      c.verdict = verdict(ok == static_cast<int>(f3.peak_ok.size()));
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 3a",
                  "Each module's value function peaks where its prey is caught in one "
                  "step.",
                  "every module: top-5 cells of V_i = {h - p_i : h in actions}", "",
                  Verdict::kNotRun};
    if (f3.available) {
      int ok = 0;
      std::string counts;
      for (size_t i = 0; i < f3.value_ok.size(); ++i) {
        ok += f3.value_ok[i] ? 1 : 0;
        counts += absl::StrFormat("%s%s %d", i ? ", " : "",
                                  hunting::kPreyNames[f3.kind_of_module[i]], f3.value_top5[i]);
      }
      c.measured = absl::StrFormat("%d/%d modules (one-step cells among the 5 highest: %s)", ok,
                                   f3.value_ok.size(), counts);
      c.verdict = verdict(ok == static_cast<int>(f3.value_ok.size()));
    }
    out.push_back(c);
  }

  AppendPendulumClaims(data, stats, &out);
  return out;
}

}  // namespace mmrl::dashboard
