#include "dashboard/sections/pendulum.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "checks/spec8.h"
#include "core/pendulum/pendulum_env.h"
#include "dashboard/analysis.h"
#include "dashboard/html.h"
#include "dashboard/pendulum_optimum.h"

namespace mmrl::dashboard {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr char kSectionSpec[] = R"vl("title":@TITLE@,
"data":{"values":@DATA@},
"facet":{"column":{"field":"panel","type":"nominal","title":null,
 "sort":{"field":"order","op":"min"}}},
"spec":{"width":300,"height":220,"layer":[
 {"transform":[{"filter":"datum.kind == 'model'"}],"mark":{"type":"line","strokeWidth":1.6},
  "encoding":{"x":{"field":"theta","type":"quantitative","title":"theta (rad)","scale":{"domain":[-3.1416,3.1416]}},
   "y":{"field":"v","type":"quantitative","title":@YTITLE@},
   "color":{"field":"module","type":"nominal","sort":null,"title":"module","scale":@MODULES@},
   "detail":{"field":"segment","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'true'"}],"mark":{"type":"line","strokeDash":[5,3],"color":"black"},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "detail":{"field":"module","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'centre'"}],"mark":{"type":"point","filled":true,"size":50},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"module","type":"nominal","sort":null,"scale":@MODULES@}}}]})vl";

// Section lines of every module over |wrap(th - theta_c)| <= pi/2 (the model
// is local), with the true curves, in the section omega = 0, T = 0:
//   prediction  thdd_i = a21 wrap(th - theta_c) + k, true -g/l sin th (both
//               lengths for a non-stationary run)
//   reward      r_i = w0 + w_t t + w_tt t^2 (eq 40), true -cos th (eq 47 at T = 0)
// Returns the number of modules drawn.
int SectionRows(const ReportData& data, const ReportData::GroupSnapshots& gs,
                const std::string& panel, bool reward, JsonWriter* rows, int* max_module) {
  const int order = gs.trial;
  const RunInfo& run = data.runs[data.groups[gs.group].runs.front()];
  int modules = 0;
  for (const SnapshotArray& a : gs.arrays) {
    const std::optional<ModuleModel> m = ParseModuleModel(a, run);
    if (!m) continue;
    ++modules;
    *max_module = std::max(*max_module, m->module + 1);
    const std::string module = ModuleName(m->module);
    auto value = [&](double t) {
      return reward ? m->w[0] + m->w[1] * t + m->w[3] * t * t : m->a21 * t + m->k;
    };
    constexpr int kPoints = 41;
    for (int j = 0; j < kPoints; ++j) {
      const double local = -M_PI / 2 + M_PI * j / (kPoints - 1);
      const double raw = m->theta_c + local;
      const double th = pendulum::WrapAngle(raw);
      // A new segment where the line wraps around +-pi.
      const int segment = raw > M_PI ? 1 : raw < -M_PI ? -1 : 0;
      rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
          "model");
      rows->Key("module").String(module).Key("segment").String(absl::StrCat(module, "/", segment));
      rows->Key("theta").Number(th, 4).Key("v").Number(value(local), 4).EndObject();
    }
    rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
        "centre");
    rows->Key("module").String(module).Key("theta").Number(pendulum::WrapAngle(m->theta_c), 4);
    rows->Key("v").Number(value(0), 4).EndObject();
  }
  if (modules == 0) return 0;
  std::vector<std::pair<std::string, double>> truths = {
      {absl::StrFormat("true l=%g", run.l), run.g / run.l}};
  if (run.switch_trial > 0 && !reward)
    truths.emplace_back(absl::StrFormat("true l=%g", run.l2), run.g / run.l2);
  if (reward) truths = {{"true -cos theta", 0}};
  for (const auto& [name, gl] : truths) {
    for (int j = 0; j <= 60; ++j) {
      const double th = -M_PI + 2 * M_PI * j / 60;
      rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
          "true");
      rows->Key("module").String(name).Key("theta").Number(th, 4);
      rows->Key("v").Number(reward ? -std::cos(th) : -gl * std::sin(th), 4).EndObject();
    }
  }
  return modules;
}

}  // namespace

bool HasPendulum(const ReportData& data) {
  for (const Group& g : data.groups) {
    if (g.experiment != "hunting") return true;
  }
  return false;
}

bool Stationary(const ReportData& data, const Group& g) {
  for (int r : g.runs) {
    if (data.runs[r].switch_trial > 0) return false;
  }
  return true;
}

// With a few seeds near 1 the unclipped interval would claim more than every trial.
MeanInterval FractionInterval(std::span<const double> fractions) {
  MeanInterval m = StudentTInterval(fractions);
  if (m.n >= 2) {
    m.lo = std::clamp(m.lo, 0.0, 1.0);
    m.hi = std::clamp(m.hi, 0.0, 1.0);
  }
  return m;
}

double WindowMean(const RunInfo& run, const RunAggregate& agg, int first, int last, int condition,
                  bool success) {
  if (success) {
    const size_t n = std::min(agg.trial_reward.size(), agg.trial_upright.size());
    const std::span<const double> upright(agg.trial_upright.data(), n);
    if (condition < 0) return checks::SuccessFraction(upright, first, last);
    return checks::SuccessFraction(upright, first, last, agg.trial_condition, condition);
  }
  double sum = 0;
  int n = 0;
  for (int k = std::max(1, first); k <= last && k <= static_cast<int>(agg.trial_reward.size());
       ++k) {
    if (condition >= 0 && agg.trial_condition[k - 1] != condition) continue;
    if (std::isnan(agg.trial_reward[k - 1]) || agg.trial_steps[k - 1] <= 0) continue;
    sum += agg.trial_reward[k - 1] / (agg.trial_steps[k - 1] * run.dt);
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

std::optional<ModuleModel> ParseModuleModel(const SnapshotArray& a, const RunInfo& run) {
  if (a.kind != "model") return std::nullopt;
  return checks::ReadModuleModel(a.module, a.values, {run.control_cost, run.learn_r});
}

int RenderSections(const ReportData& data, const std::vector<int>& groups, bool reward,
                   Page* page) {
  int drawn = 0;
  for (int g : groups) {
    for (const bool rew : {false, true}) {
      if (rew && !reward) continue;
      JsonWriter rows;
      rows.BeginArray();
      int panels = 0, max_module = 0;
      for (const ReportData::GroupSnapshots& gs : data.other_snapshots) {
        if (gs.group != g) continue;
        panels += SectionRows(data, gs, absl::StrCat("after trial ", gs.trial), rew, &rows,
                              &max_module) > 0
                      ? 1
                      : 0;
      }
      rows.EndArray();
      if (panels == 0) continue;
      ++drawn;
      const int64_t seed = data.runs[data.groups[g].runs.front()].seed;
      page->Chart(
          Fill(kSectionSpec,
               {{"TITLE",
                 JsonString(absl::StrCat(
                     ShortGroupName(data, g), ", seed ", seed,
                     rew ? ": learned reward models r_i (dashed: true -cos theta)"
                         : ": learned prediction models thdd_i (dashed: true -g/l sin theta)"))},
                {"YTITLE", JsonString(rew ? "predicted reward at omega = 0, T = 0"
                                          : "predicted thdd at omega = 0, T = 0")},
                {"MODULES", ModuleColourScale(max_module)},
                {"DATA", rows.Take()}}));
    }
  }
  return drawn;
}

std::vector<int> SameTaskGroups(const ReportData& data, int reference,
                                const std::vector<std::string>& agents) {
  const Group& ref = data.groups[reference];
  std::map<std::pair<std::string, int>, int> best;  // (agent, modules) -> group
  for (size_t i = 0; i < data.groups.size(); ++i) {
    const Group& g = data.groups[i];
    if (g.runs.empty() || g.env_key.empty() || g.env_key != ref.env_key ||
        std::find(agents.begin(), agents.end(), g.agent) == agents.end()) {
      continue;
    }
    int& slot = best.try_emplace({g.agent, data.runs[g.runs.front()].modules}, -1).first->second;
    if (slot < 0) {
      slot = static_cast<int>(i);
      continue;
    }
    const Group& b = data.groups[slot];
    if ((g.sweep == ref.sweep) != (b.sweep == ref.sweep)) {
      if (g.sweep == ref.sweep) slot = static_cast<int>(i);
    } else if (g.runs.size() > b.runs.size()) {
      slot = static_cast<int>(i);
    }
  }
  std::vector<int> out;
  for (const auto& [key, g] : best) out.push_back(g);
  return out;
}

namespace {

// One group's per-seed values over its last fifth on one condition.
struct YardstickRow {
  std::vector<double> reward, upright_share, swung_up, delay, false_switches;
};

// The mean over a run's window trials on `condition` of series v (NaN if none).
double SeriesMean(const std::vector<double>& v, const RunAggregate& agg, int first, int last,
                  int condition, double scale) {
  double sum = 0;
  int n = 0;
  for (int k = std::max(1, first); k <= last && k <= static_cast<int>(v.size()); ++k) {
    if (agg.trial_condition[k - 1] != condition || std::isnan(v[k - 1])) continue;
    sum += v[k - 1] * scale;
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

YardstickRow MeasureYardstick(const ReportData& data, const Group& g, int condition) {
  YardstickRow row;
  const int last = g.trials, first = g.trials - std::max(1, g.trials / 5) + 1;
  const auto push = [](std::vector<double>* v, double x) {
    if (!std::isnan(x)) v->push_back(x);
  };
  for (int r : g.runs) {
    const RunInfo& run = data.runs[r];
    const RunAggregate& agg = data.aggregates[r];
    if (agg.trial_condition.empty() || !(run.trial_time > 0)) continue;
    push(&row.reward, WindowMean(run, agg, first, last, condition, false));
    push(&row.upright_share,
         SeriesMean(agg.trial_upright, agg, first, last, condition, 1 / run.trial_time));
    push(&row.swung_up, WindowMean(run, agg, first, last, condition, true));
    push(&row.delay, SeriesMean(agg.handover_delay, agg, first, last, condition, 1));
    push(&row.false_switches, SeriesMean(agg.false_switches, agg, first, last, condition, 1));
  }
  return row;
}

// "m [lo, hi]" of per-seed values, or "n/a".
std::string MeanCell(const std::vector<double>& v, int digits, bool fraction) {
  if (v.empty()) return "n/a";
  const MeanInterval m = fraction ? FractionInterval(v) : StudentTInterval(v);
  return H(FormatMeanInterval(m, digits));
}

}  // namespace

void RenderYardsticks(const ReportData& data, const std::vector<int>& groups, Page* page) {
  if (groups.empty() || data.groups[groups.front()].runs.empty()) return;
  const int run0 = data.groups[groups.front()].runs.front();
  const RunInfo& r0 = data.runs[run0];
  const int conditions = r0.switch_trial > 0 ? 2 : 1;
  const bool in_time = conditions == 2;
  std::string html =
      "<p>Yardsticks: what each agent reaches over the last fifth of its trials, per pendulum, "
      "beside the optimum of the task (core/pendulum/optimum.h). Score = (average reward + 1) / "
      "(the optimum's + 1): 0 is hanging at rest (r = -1 per s), 1 the optimum [A]. Means over "
      "seeds with Student-t 95% intervals.</p><div class=\"scroll\"><table><tr><th>agent</th>"
      "<th>seeds</th><th>pendulum</th><th>average reward (1/s)</th><th>score</th>"
      "<th>share of the trial upright</th><th>trials swung up (&ge; 10 s)</th>";
  if (in_time) html += "<th>handover delay (s)</th><th>false switches per trial</th>";
  html += "</tr>\n";
  const int cols = in_time ? 9 : 7;
  std::string costs;  // what the oracles gain over the first group, in words
  for (int c = 0; c < conditions; ++c) {
    const std::string pendulum = c == 0 ? absl::StrFormat("{%g, %g}", r0.m, r0.l)
                                        : absl::StrFormat("{%g, %g}", r0.m2, r0.l2);
    const std::optional<TaskOptimum> opt = PendulumOptimumOf(data, run0, c);
    const double opt_avg = opt && opt->trial_time > 0 ? opt->result.j / opt->trial_time : kNaN;
    double first_score = kNaN;
    for (int g : groups) {
      const Group& group = data.groups[g];
      // Another task's numbers beside this task's optimum would mislead.
      if (group.env_key != data.groups[groups.front()].env_key) continue;
      const YardstickRow row = MeasureYardstick(data, group, c);
      std::string score = "n/a";
      if (!row.reward.empty() && !std::isnan(opt_avg)) {
        std::vector<double> scores;
        for (double v : row.reward) scores.push_back((v + 1) / (opt_avg + 1));
        score = MeanCell(scores, 2, false);
        const double mean = StudentTInterval(scores).mean;
        if (g == groups.front()) {
          first_score = mean;
        } else if (IsOracleAgent(group.agent) && !std::isnan(first_score)) {
          absl::StrAppend(&costs, costs.empty() ? "" : "; ", pendulum, ": ", AgentTitleOf(data, g),
                          " ", Num(mean, 2), " against ", AgentTitleOf(data, groups.front()), "'s ",
                          Num(first_score, 2), " (difference ", Num(mean - first_score, 2), ")");
        }
      }
      absl::StrAppend(&html, "<tr><td>", H(AgentTitleOf(data, g)), "</td><td>", group.runs.size(),
                      "</td><td>", H(pendulum), "</td><td>", MeanCell(row.reward, 3, false),
                      "</td><td>", score, "</td><td>", MeanCell(row.upright_share, 2, true),
                      "</td><td>", MeanCell(row.swung_up, 2, true), "</td>");
      if (in_time) {
        absl::StrAppend(&html, "<td>", MeanCell(row.delay, 2, false), "</td><td>",
                        MeanCell(row.false_switches, 2, false), "</td>");
      }
      html += "</tr>\n";
    }
    if (opt) {
      absl::StrAppend(&html, "<tr><td><i>optimum</i></td><td></td><td>", H(pendulum), "</td><td>",
                      Num(opt_avg, 3), "</td><td>1</td><td>", Num(opt->result.upright_share, 2),
                      "</td><td>", Num(opt->result.upright_time, 3), " s up per trial (mean)</td>",
                      in_time ? "<td></td><td></td>" : "", "</tr>\n");
    } else {
      absl::StrAppend(&html, "<tr><td><i>optimum</i></td><td colspan=\"", cols - 1,
                      "\">not solved (mmrl report --optimum-nodes 0, or trials longer than the "
                      "solver's limit)</td></tr>\n");
    }
  }
  html += "</table></div>\n";
  if (!costs.empty()) {
    absl::StrAppend(&html,
                    "<p>What inferring the context or learning the models costs, in score: the "
                    "oracle's minus the learner's (positive: being told helps; negative: the "
                    "oracle does worse): ",
                    H(costs), ".</p>\n");
  }
  page->Add(html);
}

}  // namespace mmrl::dashboard
