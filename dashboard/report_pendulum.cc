// The pendulum figures (4-8) of the report page.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/analysis.h"
#include "dashboard/html.h"
#include "dashboard/page.h"
#include "dashboard/pendulum_analysis.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {
// ---- Figures 4-8 -----------------------------------------------------------

namespace {

constexpr char kCurvesSpec[] = R"vl("width":620,"height":300,"title":@TITLE@,
"data":{"values":@DATA@},
"layer":[
 {"transform":[{"filter":"datum.kind == 'seed'"}],
  "mark":{"type":"line","strokeWidth":0.8,"opacity":0.35},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"v","type":"quantitative","title":@YTITLE@},
   "color":{"field":"series","type":"nominal","title":"agent","sort":null},
   "detail":{"field":"run","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],
  "mark":{"type":"line","strokeWidth":2.5},
  "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"series","type":"nominal","sort":null},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"v","type":"quantitative","format":".3f"}]}}
])vl";

constexpr char kA21Spec[] = R"vl("width":440,"height":260,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"mark":{"type":"line","strokeWidth":1.5},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"a21","type":"quantitative","title":"a21 (learned slope, 1/s^2)"},
   "color":{"field":"module","type":"nominal","sort":null},
   "detail":{"field":"run","type":"nominal"},
   "tooltip":[{"field":"module","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"a21","type":"quantitative","format":".3f"}]}},
 {"data":{"values":@RULES@},"mark":{"type":"rule","strokeDash":[6,4],"color":"#555"},
  "encoding":{"x":{"field":"x","type":"quantitative"}}}
])vl";

constexpr char kAvgRewardSpec[] = R"vl("width":440,"height":260,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"layer":[
  {"transform":[{"filter":"datum.kind == 'seed'"}],
   "mark":{"type":"line","strokeWidth":0.8,"opacity":0.35},
   "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
    "y":{"field":"v","type":"quantitative","title":"average reward per trial (1/T) of r dt"},
    "detail":{"field":"run","type":"nominal"}}},
  {"transform":[{"filter":"datum.kind == 'mean'"}],
   "mark":{"type":"line","strokeWidth":2.2,"color":"black"},
   "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
    "tooltip":[{"field":"trial","type":"quantitative"},{"field":"v","type":"quantitative","format":".3f"}]}}]},
 {"data":{"values":@RULES@},"mark":{"type":"rule","strokeDash":[6,4],"color":"#555"},
  "encoding":{"x":{"field":"x","type":"quantitative"}}},
 {"data":{"values":@RULES@},"mark":{"type":"text","align":"left","dx":4,"dy":-110},
  "encoding":{"x":{"field":"x","type":"quantitative"},"text":{"field":"label"}}}
])vl";

constexpr char kSectionSpec[] = R"vl("title":@TITLE@,
"data":{"values":@DATA@},
"facet":{"column":{"field":"panel","type":"nominal","title":null,
 "sort":{"field":"order","op":"min"}}},
"spec":{"width":300,"height":220,"layer":[
 {"transform":[{"filter":"datum.kind == 'model'"}],"mark":{"type":"line","strokeWidth":1.6},
  "encoding":{"x":{"field":"theta","type":"quantitative","title":"theta (rad)","scale":{"domain":[-3.1416,3.1416]}},
   "y":{"field":"v","type":"quantitative","title":"predicted thdd at omega = 0, T = 0"},
   "color":{"field":"module","type":"nominal","sort":null},
   "detail":{"field":"segment","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'true'"}],"mark":{"type":"line","strokeDash":[5,3],"color":"black"},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "detail":{"field":"module","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'centre'"}],"mark":{"type":"point","filled":true,"size":50},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"module","type":"nominal","sort":null}}}]})vl";

constexpr char kPhaseSpec[] = R"vl("width":300,"height":260,"title":@TITLE@,
"data":{"values":@DATA@},
"layer":[
 {"mark":{"type":"line","strokeWidth":1,"color":"#999"},
  "encoding":{"x":{"field":"theta","type":"quantitative","title":"theta (rad)"},
   "y":{"field":"omega","type":"quantitative","title":"omega (rad/s)"},
   "order":{"field":"t","type":"quantitative"},"detail":{"field":"seg","type":"nominal"}}},
 {"mark":{"type":"point","filled":true,"size":8},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"omega","type":"quantitative"},
   "color":{"field":"t","type":"quantitative","title":"t (s)","scale":{"scheme":"viridis"}}}}
])vl";

constexpr char kTimeSpec[] = R"vl("title":@TITLE@,
"data":{"values":@DATA@},
"facet":{"row":{"field":"panel","type":"nominal","title":null,"sort":null}},
"spec":{"width":560,"height":110,"mark":{"type":"line","strokeWidth":1.2},
 "encoding":{"x":{"field":"t","type":"quantitative","title":"t (s)"},
  "y":{"field":"v","type":"quantitative","title":null},
  "color":{"field":"series","type":"nominal","sort":null}}},
"resolve":{"scale":{"y":"independent"}})vl";

// Snapshot kind "model" (core/pendulum/mlqc.h): theta_c, a21, a22, b, k, ...
constexpr size_t kModelValues = 23;

double WrapPi(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a < 0) a += 2 * M_PI;
  return a - M_PI;
}

// Section lines thdd_i(th) = a21 wrap(th - theta_c) + k of every module, over
// |wrap(th - theta_c)| <= pi/2, with the true -g/l sin th (both lengths for a
// non-stationary run). Returns the number of modules drawn.
int SectionRows(const ReportData& data, const ReportData::GroupSnapshots& gs,
                const std::string& panel, JsonWriter* rows) {
  const int order = gs.trial;
  const RunInfo& run = data.runs[data.groups[gs.group].runs.front()];
  int modules = 0;
  for (const SnapshotArray& a : gs.arrays) {
    if (a.kind != "model" || a.values.size() != kModelValues) continue;
    ++modules;
    const double theta_c = a.values[0], a21 = a.values[1], k = a.values[4];
    const std::string module = absl::StrCat("module ", a.module + 1);
    constexpr int kPoints = 41;
    for (int j = 0; j < kPoints; ++j) {
      const double local = -M_PI / 2 + M_PI * j / (kPoints - 1);
      const double raw = theta_c + local;
      const double th = WrapPi(raw);
      // A new segment where the line wraps around +-pi.
      const int segment = raw > M_PI ? 1 : raw < -M_PI ? -1 : 0;
      rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
          "model");
      rows->Key("module").String(module).Key("segment").String(absl::StrCat(module, "/", segment));
      rows->Key("theta").Number(th, 4).Key("v").Number(a21 * local + k, 4).EndObject();
    }
    rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
        "centre");
    rows->Key("module").String(module).Key("theta").Number(WrapPi(theta_c), 4);
    rows->Key("v").Number(k, 4).EndObject();
  }
  if (modules == 0) return 0;
  std::vector<std::pair<std::string, double>> truths = {
      {absl::StrFormat("true l=%g", run.l), run.g / run.l}};
  if (run.switch_trial > 0)
    truths.emplace_back(absl::StrFormat("true l=%g", run.l2), run.g / run.l2);
  for (const auto& [name, gl] : truths) {
    for (int j = 0; j <= 60; ++j) {
      const double th = -M_PI + 2 * M_PI * j / 60;
      rows->BeginObject().Key("panel").String(panel).Key("order").Int(order).Key("kind").String(
          "true");
      rows->Key("module").String(name).Key("theta").Number(th, 4);
      rows->Key("v").Number(-gl * std::sin(th), 4).EndObject();
    }
  }
  return modules;
}

// One faceted chart per group: the section lines at each snapshot trial.
int RenderSections(const ReportData& data, const std::vector<int>& groups, Page* page) {
  int drawn = 0;
  for (int g : groups) {
    JsonWriter rows;
    rows.BeginArray();
    int panels = 0;
    for (const ReportData::GroupSnapshots& gs : data.other_snapshots) {
      if (gs.group != g) continue;
      panels += SectionRows(data, gs, absl::StrCat("after trial ", gs.trial), &rows) > 0 ? 1 : 0;
    }
    rows.EndArray();
    if (panels == 0) continue;
    ++drawn;
    page->Chart(Fill(kSectionSpec,
                     {{"TITLE", JsonString(absl::StrCat(
                                    ShortGroupName(data, g), ", seed ",
                                    data.runs[data.groups[g].runs.front()].seed,
                                    ": learned section lines (dashed: true -g/l sin theta)"))},
                      {"DATA", rows.Take()}}));
  }
  return drawn;
}

// Reward-per-trial curves (one thin line per seed, the mean bold) of `groups`.
std::string CurveRows(const ReportData& data, const std::vector<int>& groups) {
  JsonWriter rows;
  rows.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    if (group.runs.empty()) continue;
    const std::string series = ShortGroupName(data, g);
    const int bin = data.aggregates[group.runs.front()].bin;
    const size_t bins = data.aggregates[group.runs.front()].bin_reward.size();
    for (size_t k = 0; k < group.runs.size(); ++k) {
      if (static_cast<int>(k) >= kMaxSeedLines) break;
      const RunAggregate& a = data.aggregates[group.runs[k]];
      for (size_t b = 0; b < a.bin_reward.size(); ++b) {
        rows.BeginObject().Key("kind").String("seed").Key("series").String(series);
        rows.Key("run").Int(data.runs[group.runs[k]].run_id);
        rows.Key("trial").Int(static_cast<long long>(b) * a.bin + 1);
        rows.Key("v").Number(a.bin_reward[b], 4).EndObject();
      }
    }
    for (size_t b = 0; b < bins; ++b) {
      double sum = 0;
      int n = 0;
      for (int r : group.runs) {
        const RunAggregate& a = data.aggregates[r];
        if (b < a.bin_reward.size() && !std::isnan(a.bin_reward[b])) {
          sum += a.bin_reward[b];
          ++n;
        }
      }
      rows.BeginObject().Key("kind").String("mean").Key("series").String(series);
      rows.Key("trial").Int(static_cast<long long>(b) * bin + 1);
      rows.Key("v").Number(n > 0 ? sum / n : std::nan(""), 4).EndObject();
    }
  }
  rows.EndArray();
  return rows.Take();
}

void RenderFigure4(const ReportData& data, Page* page) {
  const std::string claim =
      "A trained 2-module MLQC swings the pendulum up, handing responsibility from the bottom "
      "module to the top one: (a) the trajectory in (theta, omega), (b) theta, the torque and the "
      "responsibilities lambda_i against time.";
  if (!data.trace) {
    page->FigureStart(claim, data.has_traces
                                 ? "<b>not run</b>: no pendulum run stored a per-step trace "
                                   "(sweeps/figure4-6.json traces trial 100)."
                                 : "<b>not run</b>: this store has no traces table (schema "
                                   "version &lt; 3).");
    page->FigureEnd();
    return;
  }
  const ReportData::Trace& tr = *data.trace;
  const RunInfo& run = data.runs[tr.run];
  const size_t cols = tr.columns.size();
  const size_t steps = tr.data.size() / cols;
  auto col = [&](const std::string& name) -> int {
    for (size_t c = 0; c < cols; ++c) {
      if (tr.columns[c] == name) return static_cast<int>(c);
    }
    return -1;
  };
  const int ct = col("t"), cth = col("theta"), com = col("omega"), cu = col("torque");
  std::string note = absl::StrCat("Trace of trial ", tr.trial, " of run ", H(run.run_key),
                                  run.sweep.empty() ? "" : " of sweep ", H(run.sweep), " (", steps,
                                  " steps, every ");
  const size_t stride = std::max<size_t>(1, (steps + kMaxSnapshotPoints - 1) / kMaxSnapshotPoints);
  absl::StrAppend(&note, stride, " drawn). Columns: ");
  for (size_t c = 0; c < cols; ++c) absl::StrAppend(&note, c ? ", " : "", H(tr.columns[c]));
  absl::StrAppend(&note,
                  ". The trial starts from the run's start rule (SPEC 4), not necessarily "
                  "from (0, 0.1).");
  page->FigureStart(claim, note);
  if (ct < 0 || cth < 0 || com < 0) {
    page->Add("<p>The trace lacks t, theta or omega: nothing to draw.</p>");
    page->FigureEnd();
    return;
  }
  JsonWriter phase, time;
  phase.BeginArray();
  time.BeginArray();
  int seg = 0;  // a new line segment where theta wraps around +-pi
  double last_theta = tr.data.empty() ? 0.0 : tr.data[cth];
  for (size_t k = 0; k < steps; k += stride) {
    const double* row = &tr.data[k * cols];
    if (std::abs(row[cth] - last_theta) > M_PI) ++seg;
    last_theta = row[cth];
    phase.BeginObject().Key("t").Number(row[ct], 4).Key("theta").Number(row[cth], 4);
    phase.Key("seg").Int(seg);
    phase.Key("omega").Number(row[com], 4).EndObject();
    time.BeginObject().Key("panel").String("theta (rad)").Key("series").String("theta");
    time.Key("t").Number(row[ct], 4).Key("v").Number(row[cth], 4).EndObject();
    if (cu >= 0) {
      time.BeginObject().Key("panel").String("torque").Key("series").String("torque");
      time.Key("t").Number(row[ct], 4).Key("v").Number(row[cu], 4).EndObject();
    }
    for (size_t c = 0; c < cols; ++c) {
      if (tr.columns[c].rfind("lambda_", 0) != 0) continue;
      const int i = std::atoi(tr.columns[c].c_str() + 7);
      time.BeginObject().Key("panel").String("responsibility lambda_i");
      time.Key("series").String(absl::StrCat("lambda module ", i + 1));
      time.Key("t").Number(row[ct], 4).Key("v").Number(row[c], 4).EndObject();
    }
  }
  phase.EndArray();
  time.EndArray();
  page->Chart(Fill(kPhaseSpec, {{"TITLE", JsonString("(a) trajectory")}, {"DATA", phase.Take()}}));
  page->Chart(Fill(kTimeSpec, {{"TITLE", JsonString("(b) time courses")}, {"DATA", time.Take()}}));
  page->FigureEnd();
}

}  // namespace

void RenderPendulum(const ReportData& data, Page* page) {
  bool none = true;
  for (const Group& g : data.groups) none &= g.experiment == "hunting";
  const char* kNotRun = "<b>not run</b>: this database holds no pendulum runs.";

  page->Add("<section id=\"fig4\"><h2>Figure 4: swing-up trajectory</h2>\n");
  if (none) {
    page->FigureStart("A trained 2-module MLQC swings the pendulum up.", kNotRun);
    page->FigureEnd();
  } else {
    RenderFigure4(data, page);
  }
  page->Add("</section>\n");

  page->Add("<section id=\"fig5\"><h2>Figures 5 and 6: learned prediction models</h2>\n");
  std::vector<int> stationary_model_groups;
  for (size_t g = 0; g < data.groups.size(); ++g) {
    const Group& group = data.groups[g];
    if (group.experiment != "pendulum" || group.agent != "mlqc" || group.runs.empty() ||
        data.runs[group.runs.front()].switch_trial > 0)
      continue;
    stationary_model_groups.push_back(static_cast<int>(g));
  }
  page->FigureStart(
      "Before and after learning, each module's predicted acceleration thdd_i(theta) in the "
      "section omega = 0, T = 0 against the true -g/l sin theta: with 2 modules (Fig. 5) one "
      "module fits the bottom and one the top; with 8 (Fig. 6) the lines tile the circle.",
      none ? kNotRun
           : "From the stored 'model' snapshots of the first run (lowest seed) of each "
             "stationary MLQC group (layout: core/pendulum/mlqc.h): line a21 wrap(theta - "
             "theta_c) + k, drawn over |wrap(theta - theta_c)| &le; pi/2 (the model is local); "
             "dots: (theta_c, k). The reward models r_i are not drawn by this report version.");
  if (!none && RenderSections(data, stationary_model_groups, page) == 0) {
    page->Add("<p><b>not run</b>: no stationary MLQC run stored 'model' snapshots.</p>");
  }
  page->FigureEnd();
  page->Add("</section>\n");

  page->Add("<section id=\"fig7\"><h2>Figure 7: cumulative reward per trial</h2>\n");
  const Figure7Groups f7 = PickFigure7Groups(data);
  std::vector<int> short_groups, long_groups;
  for (int g : {f7.mlqc[0], f7.mlqc[1], f7.mlqc[2], f7.ac}) {
    if (g >= 0) short_groups.push_back(g);
  }
  if (f7.ac_long >= 0 && f7.ac_long != f7.ac) long_groups.push_back(f7.ac_long);
  page->FigureStart(
      "MLQC with 2, 4 or 8 modules learns the swing-up within tens of trials; the non-modular "
      "actor-critic is much slower. One thin line per seed, the mean in bold.",
      none ? kNotRun
      : short_groups.empty()
          ? "<b>not run</b>: no stationary MLQC or actor-critic pendulum group."
          : absl::StrCat("J_k = integral of r dt over trial k (trials.reward) of the groups the "
                         "scorecard uses (the sweep figure7 first, then most seeds); averaged in "
                         "bins of up to ",
                         kMaxBinsPerRun, " per run; at most ", kMaxSeedLines,
                         " seed lines per group."));
  if (!short_groups.empty()) {
    page->Chart(Fill(kCurvesSpec, {{"TITLE", JsonString("MLQC(2, 4, 8) and the actor-critic")},
                                   {"YTITLE", JsonString("J = integral of r dt per trial")},
                                   {"DATA", CurveRows(data, short_groups)}}));
  }
  if (!long_groups.empty()) {
    page->Chart(Fill(kCurvesSpec, {{"TITLE", JsonString("actor-critic, longest study")},
                                   {"YTITLE", JsonString("J = integral of r dt per trial")},
                                   {"DATA", CurveRows(data, long_groups)}}));
  }
  page->FigureEnd();
  page->Add("</section>\n");

  page->Add("<section id=\"fig8\"><h2>Figure 8: non-stationary pendulum</h2>\n");
  const int f8 = PickFigure8Group(data);
  std::string note8;
  if (none) {
    note8 = kNotRun;
  } else if (f8 < 0) {
    note8 =
        "<b>not run</b>: no non-stationary MLQC pendulum group (switch_trial &gt; 0; "
        "sweeps/figure8.json).";
  } else if (!data.has_a21) {
    note8 = "This store has no a21 source (module_metrics): (a) not drawn.";
  } else {
    const RunInfo& r0 = data.runs[data.groups[f8].runs.front()];
    note8 = absl::StrFormat(
        "%s: (a) a21 of every module of every run (%d runs) against the trial; (b) the average "
        "reward (1/%g s) of r dt per trial, one thin line per run and the mean; (c-e) the learned "
        "section lines of the first run at its snapshot trials. Dashed rule: trial %d, after "
        "which {m, l} alternates between {%g, %g} and {%g, %g}.",
        H(GroupName(data, f8)), data.groups[f8].runs.size(), r0.trial_time, r0.switch_trial, r0.m2,
        r0.l2, r0.m, r0.l);
  }
  page->FigureStart(
      "When the pendulum alternates between two lengths, the modules split between them: a21 of "
      "every module settles near the true slopes of its regime (-9.8/+9.8 short, -0.98/+0.98 "
      "long), and the average reward recovers.",
      note8);
  if (f8 >= 0) {
    const Group& group = data.groups[f8];
    const int sw = data.runs[group.runs.front()].switch_trial;
    JsonWriter rules;
    rules.BeginArray();
    rules.BeginObject().Key("x").Number(sw + 0.5, 3).Key("label").String("alternating").EndObject();
    rules.EndArray();
    const std::string rule_json = rules.Take();
    JsonWriter a21;
    a21.BeginArray();
    int points = 0;
    for (size_t k = 0; k < group.runs.size() && static_cast<int>(k) < kMaxSeedLines; ++k) {
      const RunAggregate& agg = data.aggregates[group.runs[k]];
      for (size_t m = 0; m < agg.a21.size(); ++m) {
        for (size_t t = 0; t < agg.a21[m].size(); ++t) {
          if (std::isnan(agg.a21[m][t])) continue;
          a21.BeginObject().Key("module").String(absl::StrCat("module ", m + 1));
          a21.Key("run").String(absl::StrCat(data.runs[group.runs[k]].run_id, "/", m));
          a21.Key("trial").Int(static_cast<long long>(t) + 1);
          a21.Key("a21").Number(agg.a21[m][t], 4).EndObject();
          ++points;
        }
      }
    }
    a21.EndArray();
    if (points > 0) {
      page->Chart(Fill(kA21Spec, {{"TITLE", JsonString("(a) a21 of every module and run")},
                                  {"DATA", a21.Take()},
                                  {"RULES", rule_json}}));
    }
    JsonWriter avg;
    avg.BeginArray();
    const int T = group.trials;
    std::vector<double> sum(static_cast<size_t>(std::max(0, T)), 0.0);
    std::vector<int> n(sum.size(), 0);
    for (size_t k = 0; k < group.runs.size(); ++k) {
      const RunInfo& run = data.runs[group.runs[k]];
      const RunAggregate& agg = data.aggregates[group.runs[k]];
      for (size_t t = 0; t < agg.trial_reward.size() && t < sum.size(); ++t) {
        if (std::isnan(agg.trial_reward[t]) || agg.trial_steps[t] <= 0) continue;
        const double v = agg.trial_reward[t] / (agg.trial_steps[t] * run.dt);
        sum[t] += v;
        ++n[t];
        if (static_cast<int>(k) >= kMaxSeedLines) continue;
        avg.BeginObject().Key("kind").String("seed").Key("run").Int(run.run_id);
        avg.Key("trial").Int(static_cast<long long>(t) + 1).Key("v").Number(v, 4).EndObject();
      }
    }
    for (size_t t = 0; t < sum.size(); ++t) {
      if (n[t] == 0) continue;
      avg.BeginObject().Key("kind").String("mean").Key("trial").Int(static_cast<long long>(t) + 1);
      avg.Key("v").Number(sum[t] / n[t], 4).EndObject();
    }
    avg.EndArray();
    page->Chart(Fill(kAvgRewardSpec, {{"TITLE", JsonString("(b) average reward per trial")},
                                      {"DATA", avg.Take()},
                                      {"RULES", rule_json}}));
    RenderSections(data, {f8}, page);
  }
  page->FigureEnd();
  page->Add("</section>\n");
}

}  // namespace mmrl::dashboard
