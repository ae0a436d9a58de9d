// The pendulum figures (4-8) of the report page.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/pendulum/pendulum_env.h"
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
   "color":{"field":"agent","type":"nominal","title":"agent","sort":null,"scale":@COLOURS@},
   "detail":{"field":"run","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],
  "mark":{"type":"line","strokeWidth":2.5},
  "encoding":{"x":{"field":"trial","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"agent","type":"nominal","sort":null,"scale":@COLOURS@},
   "detail":{"field":"series","type":"nominal"},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"v","type":"quantitative","format":".3f"}]}}
])vl";

constexpr char kA21Spec[] = R"vl("width":440,"height":260,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"mark":{"type":"line","strokeWidth":1.5},
  "encoding":{"x":{"field":"trial","type":"quantitative","title":"trial"},
   "y":{"field":"a21","type":"quantitative","title":"a21 (learned slope, 1/s^2)"},
   "color":{"field":"module","type":"nominal","sort":null,"scale":@MODULES@},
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
   "y":{"field":"v","type":"quantitative","title":@YTITLE@},
   "color":{"field":"module","type":"nominal","sort":null,"title":"module","scale":@MODULES@},
   "detail":{"field":"segment","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'true'"}],"mark":{"type":"line","strokeDash":[5,3],"color":"black"},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "detail":{"field":"module","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'centre'"}],"mark":{"type":"point","filled":true,"size":50},
  "encoding":{"x":{"field":"theta","type":"quantitative"},"y":{"field":"v","type":"quantitative"},
   "color":{"field":"module","type":"nominal","sort":null,"scale":@MODULES@}}}]})vl";

// Figures 5 and 6 over all seeds: each module's (theta_c, a21) at the latest
// snapshot, coloured by its role under SPEC 8's Fig. 5 band.
constexpr char kModelsSpec[] = R"vl("width":420,"height":240,"title":@TITLE@,
"layer":[
 {"data":{"values":[{"lo":4,"hi":12},{"lo":-12,"hi":-4}]},"mark":{"type":"rect","color":"#eee"},
  "encoding":{"y":{"field":"lo","type":"quantitative"},"y2":{"field":"hi"}}},
 {"data":{"values":@DATA@},"mark":{"type":"point","filled":true,"size":46,"opacity":0.85},
  "encoding":{"x":{"field":"theta","type":"quantitative","title":"module centre theta_c (rad)","scale":{"domain":[-3.1416,3.1416]}},
   "y":{"field":"a21","type":"quantitative","title":"learned a21 (1/s^2)"},
   "color":{"field":"role","type":"nominal","title":"role (SPEC 8 band)","scale":{"domain":["bottom","top","neither"],"range":["#2b83ba","#d7191c","#999999"]}},
   "shape":{"field":"learned","type":"nominal","title":"seed","scale":{"domain":["learned","not learned"],"range":["circle","cross"]}},
   "tooltip":[{"field":"seed","type":"quantitative"},{"field":"module","type":"nominal"},
    {"field":"a21","type":"quantitative","format":".2f"},{"field":"q_tt","type":"quantitative","format":".2f","title":"Q_tt"},
    {"field":"peak","type":"quantitative","format":".2f","title":"reward peak"},
    {"field":"cl","type":"quantitative","format":".2f","title":"max Re eig(A-BK)"},{"field":"role","type":"nominal"}]}}
])vl";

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
  "color":{"field":"series","type":"nominal","sort":null,"title":null,"scale":@COLOURS@}}},
"resolve":{"scale":{"y":"independent"}})vl";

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

// One faceted chart per group (the section lines at each snapshot trial of
// its first run): the prediction models, and with `reward` the reward models.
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

// Every seed of a Figure 5/6 group at its latest snapshot: (theta_c, a21) of
// each module, coloured by role. Returns the number of modules drawn.
int RenderAllSeeds(const ReportData& data, int g, Page* page) {
  const Figure56Check check = CheckFigure56(data, g);
  JsonWriter rows;
  rows.BeginArray();
  int points = 0, snapshot = 0;
  for (const Figure56Seed& s : check.seeds) {
    snapshot = s.snapshot_trial;
    const double tau = data.runs[s.run].tau;
    for (const ReportData::RunSnapshots& rs : data.latest_models) {
      if (rs.run != s.run) continue;
      for (const SnapshotArray& a : rs.arrays) {
        const std::optional<ModuleModel> m = ParseModuleModel(a, data.runs[s.run]);
        if (!m) continue;
        ++points;
        rows.BeginObject().Key("seed").Int(s.seed).Key("module").String(ModuleName(m->module));
        rows.Key("theta").Number(pendulum::WrapAngle(m->theta_c), 4).Key("a21").Number(m->a21, 4);
        rows.Key("q_tt").Number(m->q_tt, 4).Key("peak").Number(m->peak, 4);
        rows.Key("cl").Number(m->cl_max_re, 4);
        rows.Key("role").String(IsBottomModule(*m)     ? "bottom"
                                : IsTopModule(*m, tau) ? "top"
                                                       : "neither");
        rows.Key("learned").String(s.learned ? "learned" : "not learned").EndObject();
      }
    }
  }
  rows.EndArray();
  if (points == 0) return 0;
  page->Chart(
      Fill(kModelsSpec,
           {{"TITLE", JsonString(absl::StrCat(ShortGroupName(data, g), ": every seed after trial ",
                                              snapshot, " (grey bands: |a21| in [4, 12])"))},
            {"DATA", rows.Take()}}));
  return points;
}

std::string CurveColours(const ReportData& data, const std::vector<int>& groups) {
  std::vector<std::string> keys;
  for (int g : groups) {
    if (!data.groups[g].runs.empty()) keys.push_back(AgentKey(data, g));
  }
  return ColourScale(keys);
}

// Reward-per-trial curves (one thin line per seed, the mean bold) of `groups`.
std::string CurveRows(const ReportData& data, const std::vector<int>& groups) {
  JsonWriter rows;
  rows.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    if (group.runs.empty()) continue;
    const std::string series = ShortGroupName(data, g);
    const std::string key = AgentKey(data, g);
    const int bin = data.aggregates[group.runs.front()].bin;
    const size_t bins = data.aggregates[group.runs.front()].bin_reward.size();
    for (size_t k = 0; k < group.runs.size(); ++k) {
      if (static_cast<int>(k) >= kMaxSeedLines) break;
      const RunAggregate& a = data.aggregates[group.runs[k]];
      for (size_t b = 0; b < a.bin_reward.size(); ++b) {
        rows.BeginObject().Key("kind").String("seed").Key("series").String(series);
        rows.Key("agent").String(key);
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
      rows.Key("agent").String(key);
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
  int lambdas = 0;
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
      time.Key("series").String(absl::StrCat("lambda, ", ModuleName(i)));
      lambdas = std::max(lambdas, i + 1);
      time.Key("t").Number(row[ct], 4).Key("v").Number(row[c], 4).EndObject();
    }
  }
  phase.EndArray();
  time.EndArray();
  page->Chart(Fill(kPhaseSpec, {{"TITLE", JsonString("(a) trajectory")}, {"DATA", phase.Take()}}));
  page->Chart(Fill(kTimeSpec,
                   {{"TITLE", JsonString("(b) time courses")},
                    {"COLOURS", ModuleColourScale(lambdas, "lambda, ",
                                                  {{"theta", "#333333"}, {"torque", "#8c8c8c"}})},
                    {"DATA", time.Take()}}));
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

  page->Add(
      "<section id=\"fig5\"><h2>Figures 5 and 6: learned prediction and reward "
      "models</h2>\n");
  const Figure56Groups f56 = PickFigure56Groups(data);
  for (const int n : {2, 8}) {
    const int g = n == 2 ? f56.fig5 : f56.fig6;
    const std::string claim =
        n == 2 ? "Fig. 5, 2 modules, before and after learning: the two linear prediction models "
                 "approximate the gravity term, one the negative feedback around the bottom and "
                 "one the positive feedback around the top; the two quadratic reward models "
                 "approximate the cosine reward with parabolas."
               : "Fig. 6, 8 modules: two modules specialise at the bottom, three near the top and "
                 "two in between; modularisation works with redundant modules.";
    std::string note;
    if (none) {
      note = kNotRun;
    } else if (g < 0) {
      note = absl::StrFormat(
          "<b>not run</b>: no stationary MLQC group with %d modules stored 'model' snapshots "
          "(sweeps/figure4-6.json).",
          n);
    } else {
      const Group& group = data.groups[g];
      const RunInfo& first = data.runs[group.runs.front()];
      const double L = data.aggregates[group.runs.front()].trials_to_criterion;
      note = absl::StrCat(
          "Group ", H(GroupName(data, g)), ". The line charts show one run, the lowest seed (seed ",
          first.seed, ", learning trial L = ", Num(L, 0),
          "), at each of its snapshot trials (the earliest stands for &ldquo;before "
          "learning&rdquo;), from "
          "the 'model' snapshots (layout: core/pendulum/mlqc.h), in the section omega = 0, T = 0: "
          "a21 wrap(theta &minus; theta_c) + k and w0 + w_t t + w_tt t^2 (t = wrap(theta &minus; "
          "theta_c)), drawn over |t| &le; pi/2 (the models are local); dots: each model at its "
          "centre theta_c. The scatter shows every seed at its latest snapshot: each module's "
          "(theta_c, a21), coloured by the role SPEC 8's Fig. 5 band gives it (bottom: a21 in "
          "[&minus;12, &minus;4], Q_tt &lt; 0, max Re eig(A &minus; BK) &gt; 0; top: a21 in [4, "
          "12], Q_tt &gt; 0, reward peak within 0.5 rad of pi, max Re eig(A &minus; BK) &lt; "
          "1/(2 tau)); the controller is the stored P with K = (b / R_i)(P01, P11).");
      if (n == 8) {
        absl::StrAppend(&note, " Other stationary MLQC groups are summarised under Robustness.");
      }
    }
    page->FigureStart(claim, note);
    if (g >= 0) {
      RenderSections(data, {g}, /*reward=*/true, page);
      RenderAllSeeds(data, g, page);
    }
    page->FigureEnd();
  }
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
                                   {"COLOURS", CurveColours(data, short_groups)},
                                   {"DATA", CurveRows(data, short_groups)}}));
  }
  if (!long_groups.empty()) {
    page->Chart(Fill(kCurvesSpec, {{"TITLE", JsonString("actor-critic, longest study")},
                                   {"YTITLE", JsonString("J = integral of r dt per trial")},
                                   {"COLOURS", CurveColours(data, long_groups)},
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
    int points = 0, max_modules = 0;
    for (size_t k = 0; k < group.runs.size() && static_cast<int>(k) < kMaxSeedLines; ++k) {
      const RunAggregate& agg = data.aggregates[group.runs[k]];
      for (size_t m = 0; m < agg.a21.size(); ++m) {
        for (size_t t = 0; t < agg.a21[m].size(); ++t) {
          if (std::isnan(agg.a21[m][t])) continue;
          max_modules = std::max(max_modules, static_cast<int>(m) + 1);
          a21.BeginObject().Key("module").String(ModuleName(static_cast<int>(m)));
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
                                  {"MODULES", ModuleColourScale(max_modules)},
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
    RenderSections(data, {f8}, /*reward=*/false, page);
  }
  page->FigureEnd();
  page->Add("</section>\n");
}

}  // namespace mmrl::dashboard
