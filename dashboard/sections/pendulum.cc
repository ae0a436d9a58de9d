#include "dashboard/sections/pendulum.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "checks/spec8.h"
#include "core/pendulum/pendulum_env.h"
#include "dashboard/html.h"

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

}  // namespace mmrl::dashboard
