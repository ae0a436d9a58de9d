#include "dashboard/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "absl/strings/str_format.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/optimum.h"
#include "runner/config.h"
#include "runner/hunting_config.h"

namespace mmrl::dashboard {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(double v, int digits = 3) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "never" : "-inf";
  return absl::StrFormat("%.*f", digits, v);
}

std::string MeanCi(const GroupStats& s, int digits = 2) {
  if (s.t.n == 0) return "no runs";
  if (s.t.n < 2) return absl::StrFormat("%s (n=1, no interval)", Fmt(s.t.mean, digits));
  return absl::StrFormat("%s [%s, %s] (n=%d)", Fmt(s.t.mean, digits), Fmt(s.t.lo, digits),
                         Fmt(s.t.hi, digits), s.t.n);
}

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

std::vector<Comparison> ComputeComparisons(const ReportData& data,
                                           const std::vector<GroupStats>& stats) {
  // The best configuration of each baseline agent per (sweep, experiment, trials).
  std::map<std::tuple<std::string, std::string, int, std::string>, const GroupStats*> best;
  for (const GroupStats& b : stats) {
    const Group& bg = data.groups[b.group];
    if (IsMmrlAgent(bg.agent) || b.finals.empty()) continue;
    const bool lower = MetricOf(bg.experiment).lower_is_better;
    const GroupStats*& slot = best[{bg.sweep, bg.experiment, bg.trials, bg.agent}];
    if (slot == nullptr || (lower ? b.t.mean < slot->t.mean : b.t.mean > slot->t.mean)) slot = &b;
  }
  std::vector<Comparison> out;
  for (const GroupStats& m : stats) {
    const Group& mg = data.groups[m.group];
    if (!IsMmrlAgent(mg.agent) || m.finals.empty()) continue;
    const bool lower = MetricOf(mg.experiment).lower_is_better;
    for (const auto& [key, b] : best) {
      if (std::get<0>(key) != mg.sweep || std::get<1>(key) != mg.experiment ||
          std::get<2>(key) != mg.trials) {
        continue;
      }
      Comparison c;
      c.mmrl_group = m.group;
      c.baseline_group = b->group;
      c.test = MannWhitneyU(m.finals, b->finals);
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
    const bool is_default = std::any_of(
        group.aliases.begin(), group.aliases.end(),
        [](const std::vector<std::pair<std::string, std::string>>& p) { return p.empty(); });
    if (group.experiment != "hunting" || !is_default) continue;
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
    const hunting::Move p = hunting::kPreyMoves[kind];
    const std::vector<double>& f = prediction[i]->values;
    const int peak = static_cast<int>(std::max_element(f.begin(), f.end()) - f.begin());
    c.kind_of_module.push_back(kind);
    c.prediction_peak.push_back(peak);
    c.peak_mass.push_back(f[peak]);
    c.peak_ok.push_back(peak == hunting::CellIndex(2 + p.dx, 1 + p.dy) && f[peak] >= 0.9);
    // The five cells from which module i's prey is caught in one step: d = h - p.
    std::set<int> expected;
    for (const hunting::Move& h : hunting::kActions)
      expected.insert(hunting::CellIndex(h.dx - p.dx, h.dy - p.dy));
    std::vector<int> order(hunting::kCells);
    for (int k = 0; k < hunting::kCells; ++k) order[k] = k;
    const std::vector<double>& v = value[i]->values;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return v[a] > v[b]; });
    int in_top5 = 0;
    for (int k = 0; k < 5; ++k) in_top5 += static_cast<int>(expected.count(order[k]));
    c.value_top5.push_back(in_top5);
    c.value_ok.push_back(in_top5 == 5);
  }
  return c;
}

namespace {
std::string GroupLabel(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  return absl::StrCat(group.agent, " ", group.label, group.sweep.empty() ? "" : " in ",
                      group.sweep);
}
bool Stationary(const ReportData& data, const Group& g) {
  for (int r : g.runs) {
    if (data.runs[r].switch_trial > 0) return false;
  }
  return true;
}
}  // namespace

Figure7Groups PickFigure7Groups(const ReportData& data) {
  Figure7Groups f;
  // Is group a a better pick than b? The figure7 sweep, then most seeds, then
  // the trial count closest to 100 (at least 100), then the first.
  auto better = [&](int a, int b, bool longest) {
    if (b < 0) return true;
    const Group &ga = data.groups[a], &gb = data.groups[b];
    if (longest && ga.trials != gb.trials) return ga.trials > gb.trials;
    if ((ga.sweep == "figure7") != (gb.sweep == "figure7")) return ga.sweep == "figure7";
    if (ga.runs.size() != gb.runs.size()) return ga.runs.size() > gb.runs.size();
    const bool a100 = ga.trials >= 100, b100 = gb.trials >= 100;
    if (a100 != b100) return a100;
    return a100 ? ga.trials < gb.trials : ga.trials > gb.trials;
  };
  for (size_t i = 0; i < data.groups.size(); ++i) {
    const Group& g = data.groups[i];
    const int gi = static_cast<int>(i);
    if (g.experiment != "pendulum" || g.runs.empty() || !Stationary(data, g)) continue;
    if (g.agent == "mlqc") {
      for (int k = 0; k < 3; ++k) {
        if (data.runs[g.runs.front()].modules == kFigure7Modules[k] && better(gi, f.mlqc[k], false))
          f.mlqc[k] = gi;
      }
    } else if (g.agent == "actor-critic") {
      if (better(gi, f.ac, false)) f.ac = gi;
      if (better(gi, f.ac_long, true)) f.ac_long = gi;
    }
  }
  return f;
}

LearningSummary SummariseLearning(const ReportData& data, int group, double within) {
  LearningSummary s;
  std::vector<double> learned_l;
  for (int r : data.groups[group].runs) {
    const double L = data.aggregates[r].trials_to_criterion;
    if (std::isnan(L)) continue;
    s.per_seed.push_back(L);
    if (L <= within) learned_l.push_back(L);
  }
  s.n = static_cast<int>(s.per_seed.size());
  s.learned = static_cast<int>(learned_l.size());
  if (s.n > 0) {
    s.learned_ci = WilsonInterval(s.learned, s.n);
    s.median_all = MedianWithInterval(s.per_seed).median;
  }
  if (!learned_l.empty()) s.median_learned = MedianWithInterval(learned_l).median;
  return s;
}

int PickFigure8Group(const ReportData& data) {
  int best = -1;
  for (size_t i = 0; i < data.groups.size(); ++i) {
    const Group& g = data.groups[i];
    if (g.experiment != "pendulum" || g.agent != "mlqc" || g.runs.empty() ||
        data.runs[g.runs.front()].switch_trial <= 0)
      continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const Group& b = data.groups[best];
    if ((g.sweep == "figure8") != (b.sweep == "figure8")) {
      if (g.sweep == "figure8") best = static_cast<int>(i);
    } else if (g.runs.size() > b.runs.size()) {
      best = static_cast<int>(i);
    }
  }
  return best;
}

Figure8Split MeasureFigure8(const ReportData& data, int group) {
  Figure8Split s;
  const Group& g = data.groups[group];
  s.switch_trial = data.runs[g.runs.front()].switch_trial;
  s.reward_last = s.switch_trial;
  s.reward_first = std::max(1, s.switch_trial - 9);
  std::vector<double> rewards;
  std::map<std::string, int> splits;
  for (int r : g.runs) {
    const RunInfo& run = data.runs[r];
    const RunAggregate& agg = data.aggregates[r];
    const int t = s.switch_trial;
    if (!agg.a21.empty() && t >= 1) {
      int neg = 0, pos = 0;
      bool complete = true;
      for (const std::vector<double>& m : agg.a21) {
        if (t > static_cast<int>(m.size()) || std::isnan(m[t - 1])) {
          complete = false;
          break;
        }
        neg += m[t - 1] < 0 ? 1 : 0;
        pos += m[t - 1] > 0 ? 1 : 0;
      }
      if (complete) {
        ++s.n;
        s.both_sides += (neg > 0 && pos > 0) ? 1 : 0;
        s.two_two += (neg == 2 && pos == 2) ? 1 : 0;
        ++splits[absl::StrFormat("%d+%d", neg, pos)];
      }
    }
    double sum = 0;
    int n = 0;
    for (int k = s.reward_first; k <= s.reward_last; ++k) {
      if (k > static_cast<int>(agg.trial_reward.size()) || agg.trial_condition[k - 1] != 0 ||
          std::isnan(agg.trial_reward[k - 1]) || agg.trial_steps[k - 1] <= 0)
        continue;
      sum += agg.trial_reward[k - 1] / (agg.trial_steps[k - 1] * run.dt);
      ++n;
    }
    if (n > 0) rewards.push_back(sum / n);
  }
  for (const auto& [k, v] : splits)
    absl::StrAppend(&s.splits, s.splits.empty() ? "" : ", ", k, " x", v);
  s.reward = StudentTInterval(rewards);
  return s;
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
    ClaimResult c{"Fig. 2", "CQ-L is not significantly better than flat Q-learning.",
                  "0.5 <= F_CQL / F_flatQ <= 1.5", "", Verdict::kNotRun};
    if (usable(flat) && usable(cql)) {
      const double ratio = cql->t.mean / flat->t.mean;
      const MannWhitney mw = MannWhitneyU(cql->finals, flat->finals);
      c.measured = absl::StrFormat("ratio %s; Mann-Whitney p = %.3g", Fmt(ratio, 2), mw.p);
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

  // Pendulum (Figures 4-8).
  bool any_pendulum = false;
  for (const Group& g : data.groups) any_pendulum |= g.experiment != "hunting";
  for (const char* fig : {"Fig. 4", "Fig. 5", "Fig. 6"}) {
    ClaimResult p{fig, "", "see SPEC 8", "", Verdict::kNotRun};
    const std::string f = fig;
    if (f == "Fig. 4")
      p.claim =
          "A trained 2-module MLQC swings up with a handover of responsibility from the bottom "
          "to the top module.";
    if (f == "Fig. 5")
      p.claim =
          "With 2 modules, one learns the bottom (a21 in [-12,-4]) and one the top (a21 in "
          "[+4,+12]) linear model.";
    if (f == "Fig. 6") p.claim = "With 8 modules the linear models tile the state space.";
    if (any_pendulum) {
      p.measured = "pendulum data present: drawn below, not scored by this report version";
      p.verdict = Verdict::kNotMeasurable;
    }
    out.push_back(p);
  }

  // Figure 7 (SPEC 8): learning trial L per seed.
  const Figure7Groups f7 = PickFigure7Groups(data);
  const auto l_text = [&](int g) {
    const LearningSummary ls = SummariseLearning(data, g, kLearnedWithinTrials);
    std::string per_seed;
    for (double L : ls.per_seed)
      absl::StrAppend(&per_seed, per_seed.empty() ? "" : ", ", Fmt(L, 0));
    return std::make_pair(ls, per_seed);
  };
  const char* kNoUpright = "pendulum runs exist, but the store has no upright_time column";
  for (int k = 0; k < 3; ++k) {
    const int n = kFigure7Modules[k];
    ClaimResult c{"Fig. 7",
                  absl::StrFormat("MLQC(%d) learns the swing-up from random models within 100 "
                                  "trials.",
                                  n),
                  n == 2 ? ">= 5/10 seeds with L <= 100 and median L of learned seeds <= 40 "
                           "(floor; goal >= 8/10)"
                         : ">= 8/10 seeds with L <= 100 (floor)",
                  "", Verdict::kNotRun};
    const int g = f7.mlqc[k];
    if (g >= 0 && !data.has_t_up) {
      c.measured = kNoUpright;
      c.verdict = Verdict::kNotMeasurable;
    } else if (g >= 0) {
      const auto [ls, per_seed] = l_text(g);
      c.measured = absl::StrFormat(
          "%d/%d learned (Wilson 95%% [%s, %s]); median L of learned seeds %s; L per seed: %s "
          "[%s]",
          ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2), Fmt(ls.learned_ci.hi, 2),
          Fmt(ls.median_learned, 1), per_seed, GroupLabel(data, g));
      const bool rate = n == 2 ? ls.learned >= 0.5 * ls.n : ls.learned >= 0.8 * ls.n;
      c.verdict = verdict(ls.n > 0 && rate && (n != 2 || ls.median_learned <= 40));
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 7", "MLQC(2) learns fastest of n = 2, 4, 8.",
                  "goal: median L (all seeds, never = inf) of n = 2 <= those of n = 4 and 8", "",
                  Verdict::kNotRun};
    if (f7.mlqc[0] >= 0 && f7.mlqc[1] >= 0 && f7.mlqc[2] >= 0 && data.has_t_up) {
      double med[3];
      for (int k = 0; k < 3; ++k) med[k] = SummariseLearning(data, f7.mlqc[k], 100).median_all;
      c.measured = absl::StrFormat("median L: n=2 %s, n=4 %s, n=8 %s", Fmt(med[0], 1),
                                   Fmt(med[1], 1), Fmt(med[2], 1));
      c.verdict = verdict(med[0] <= med[1] && med[0] <= med[2]);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 7", "The non-modular actor-critic is much slower than MLQC.",
                  "actor-critic learns in <= 2/10 seeds within 100 trials (floor); its L over the "
                  "longest study reported",
                  "", Verdict::kNotRun};
    if (f7.ac >= 0 && !data.has_t_up) {
      c.measured = kNoUpright;
      c.verdict = Verdict::kNotMeasurable;
    } else if (f7.ac >= 0) {
      const LearningSummary ls = SummariseLearning(data, f7.ac, kLearnedWithinTrials);
      c.measured = absl::StrFormat("%d/%d learned within 100 trials (Wilson 95%% [%s, %s]) [%s]",
                                   ls.learned, ls.n, Fmt(ls.learned_ci.lo, 2),
                                   Fmt(ls.learned_ci.hi, 2), GroupLabel(data, f7.ac));
      const int lg = f7.ac_long >= 0 ? f7.ac_long : f7.ac;
      const auto [longs, per_seed] = l_text(lg);
      c.measured += absl::StrFormat("; over %d trials: L per seed %s, median %s",
                                    data.groups[lg].trials, per_seed, Fmt(longs.median_all, 1));
      c.verdict = verdict(ls.n > 0 && ls.learned <= 0.2 * ls.n);
    }
    out.push_back(c);
  }
  {
    ClaimResult c{"Fig. 7", "Every MLQC(n) learns faster than the actor-critic.",
                  "goal: median L of each MLQC(n) < median L of the actor-critic (longest study)",
                  "", Verdict::kNotRun};
    const int lg = f7.ac_long >= 0 ? f7.ac_long : f7.ac;
    int present = 0, faster = 0;
    std::string text;
    if (lg >= 0 && data.has_t_up) {
      const double ac_med = SummariseLearning(data, lg, 100).median_all;
      for (int k = 0; k < 3; ++k) {
        if (f7.mlqc[k] < 0) continue;
        ++present;
        const double med = SummariseLearning(data, f7.mlqc[k], 100).median_all;
        faster += (med < ac_med) ? 1 : 0;
        absl::StrAppend(&text, text.empty() ? "" : ", ", "MLQC(", kFigure7Modules[k], ") ",
                        Fmt(med, 1));
      }
      if (present > 0) {
        c.measured = absl::StrFormat("median L: %s; actor-critic %s (%d trials)", text,
                                     Fmt(ac_med, 1), data.groups[lg].trials);
        c.verdict = verdict(faster == present);
      }
    }
    out.push_back(c);
  }

  // Figure 8 (SPEC 8 floor): the split at the switch trial.
  const int f8 = PickFigure8Group(data);
  const Figure8Split split = f8 >= 0 ? MeasureFigure8(data, f8) : Figure8Split();
  {
    ClaimResult c{"Fig. 8", "Before the switch the modules take both signs of a21.",
                  ">= 9/10 runs with a module of a21 < 0 and one of a21 > 0 at the switch trial "
                  "(floor)",
                  "", Verdict::kNotRun};
    ClaimResult d{"Fig. 8", "At the switch the 4 modules split 2+2 between the bottom and the top.",
                  ">= 4/10 runs with a 2+2 split at the switch trial (floor; goal >= 6/10)", "",
                  Verdict::kNotRun};
    ClaimResult e{"Fig. 8", "The short pendulum {1,1} is swung up in the stationary phase.",
                  "average reward (1/trial time) of r dt on trials 41-50, mean over runs >= +0.2 "
                  "(floor)",
                  "", Verdict::kNotRun};
    if (f8 >= 0) {
      const std::string where =
          absl::StrFormat(" at trial %d [%s]", split.switch_trial, GroupLabel(data, f8));
      if (split.n == 0) {
        c.measured = d.measured =
            "no run of the group has a21 of every module at the switch trial" + where;
        c.verdict = d.verdict = Verdict::kNotMeasurable;
      } else {
        const Interval both = WilsonInterval(split.both_sides, split.n);
        const Interval two = WilsonInterval(split.two_two, split.n);
        c.measured = absl::StrFormat(
            "%d/%d runs (Wilson 95%% [%s, %s]); splits (a21<0 + a21>0): "
            "%s%s",
            split.both_sides, split.n, Fmt(both.lo, 2), Fmt(both.hi, 2), split.splits, where);
        d.measured = absl::StrFormat("%d/%d runs (Wilson 95%% [%s, %s])%s", split.two_two, split.n,
                                     Fmt(two.lo, 2), Fmt(two.hi, 2), where);
        c.verdict = verdict(split.both_sides >= 0.9 * split.n);
        d.verdict = verdict(split.two_two >= 0.4 * split.n);
      }
      if (split.reward.n == 0) {
        e.measured = "no run of the group has trials 41-50 on {1,1}";
        e.verdict = Verdict::kNotMeasurable;
      } else {
        e.measured = absl::StrFormat("%s [%s, %s] (n=%d; trials %d-%d)", Fmt(split.reward.mean, 3),
                                     Fmt(split.reward.lo, 3), Fmt(split.reward.hi, 3),
                                     split.reward.n, split.reward_first, split.reward_last);
        e.verdict = verdict(split.reward.mean >= 0.2);
      }
    }
    out.push_back(c);
    out.push_back(d);
    out.push_back(e);
  }
  {
    ClaimResult p{"Fig. 8",
                  "At trial 200 the 4 modules cover the 4 regimes (short and long pendulum, "
                  "bottom and top).",
                  "goal (SPEC 8): >= 8/10 runs", "", Verdict::kNotRun};
    if (f8 >= 0) {
      p.measured = "drawn below, not scored by this report version";
      p.verdict = Verdict::kNotMeasurable;
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace mmrl::dashboard
