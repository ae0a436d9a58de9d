#include "dashboard/report.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "core/hunting/hunting_env.h"
#include "dashboard/analysis.h"
#include "dashboard/chart_assets.h"
#include "dashboard/html.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {
namespace {

// Most seeds drawn as thin lines per group in Figure 7; the mean uses all.
constexpr int kMaxSeedLines = 20;
// Most per-run points per group in the final-performance chart (the mean and
// its interval always use every run).
constexpr size_t kMaxRunPoints = 100;
// Longest snapshot array drawn (longer ones are strided).
constexpr size_t kMaxSnapshotPoints = 1000;

std::string H(std::string_view text) { return EscapeHtml(text); }

std::string Num(double v, int digits = 3) {
  if (std::isnan(v)) return "&ndash;";
  if (std::isinf(v)) return v > 0 ? "never" : "&minus;&infin;";
  return absl::StrFormat("%.*f", digits, v);
}

std::string IntervalText(double lo, double hi, int digits = 2) {
  if (std::isnan(lo) || std::isnan(hi)) return "&ndash;";
  return absl::StrCat("[", Num(lo, digits), ", ", Num(hi, digits), "]");
}

const char* AgentTitle(const std::string& agent) {
  if (agent == "flat-q") return "flat Q";
  if (agent == "cql") return "CQ-L";
  if (agent == "mmrl") return "MMRL";
  return nullptr;
}

std::string AgentName(const std::string& agent) {
  const char* t = AgentTitle(agent);
  return t != nullptr ? t : agent;
}

std::string GroupName(const ReportData& data, int g, bool with_sweep = true) {
  const Group& group = data.groups[g];
  std::string s = absl::StrCat(AgentName(group.agent), " ", group.label);
  if (with_sweep && !group.sweep.empty()) absl::StrAppend(&s, " [", group.sweep, "]");
  return s;
}

constexpr char kSchema[] = R"vl("$schema":"https://vega.github.io/schema/vega-lite/v6.json",)vl";

// Replaces @NAME@ placeholders of a constant template with JSON values.
std::string Fill(std::string_view tmpl,
                 const std::vector<std::pair<std::string, std::string>>& kv) {
  std::vector<std::pair<std::string, std::string>> subs;
  for (const auto& [k, v] : kv) subs.emplace_back("@" + k + "@", v);
  return absl::StrReplaceAll(absl::string_view(tmpl.data(), tmpl.size()), subs);
}

class Page {
 public:
  void Add(std::string_view html) { body_.append(html); }

  // A chart container and its Vega-Lite spec (JSON, all strings escaped).
  void Chart(const std::string& spec) {
    const int id = ++charts_;
    absl::StrAppend(&body_, "<div class=\"chart\" id=\"chart-", id, "\" data-spec=\"spec-", id,
                    "\"></div>\n<script type=\"application/json\" id=\"spec-", id, "\">{", kSchema,
                    spec, "}</script>\n");
  }

  // The paper's claim beside a chart (or a note when there is nothing to draw).
  void FigureStart(const std::string& claim, const std::string& note) {
    absl::StrAppend(&body_, "<div class=\"fig\"><div class=\"claim\"><b>Paper:</b> ", claim);
    if (!note.empty()) absl::StrAppend(&body_, "<p class=\"note\">", note, "</p>");
    body_ += "</div><div class=\"charts\">\n";
  }
  void FigureEnd() { body_ += "</div></div>\n"; }

  int charts() const { return charts_; }
  const std::string& body() const { return body_; }

 private:
  std::string body_;
  int charts_ = 0;
};

// ---- Scorecard --------------------------------------------------------------

void RenderScorecard(const std::vector<ClaimResult>& claims, Page* page, ReportSummary* sum) {
  page->Add(
      "<section id=\"scorecard\"><h2>Scorecard</h2><p>Each claim of the paper with the acceptance "
      "band of the spec (SPEC 8), the value measured in this database and the verdict, all "
      "computed when this file was generated.</p><table class=\"score\"><tr><th>figure</th>"
      "<th>claim</th><th>band</th><th>measured</th><th>verdict</th></tr>\n");
  for (const ClaimResult& c : claims) {
    const char* cls = c.verdict == Verdict::kHeld      ? "held"
                      : c.verdict == Verdict::kNotHeld ? "notheld"
                                                       : "notrun";
    page->Add(absl::StrCat("<tr><td>", H(c.figure), "</td><td>", H(c.claim), "</td><td>", H(c.band),
                           "</td><td>", H(c.measured.empty() ? "no data" : c.measured),
                           "</td><td class=\"", cls, "\">", VerdictText(c.verdict),
                           "</td></tr>\n"));
    ++sum->claims;
    switch (c.verdict) {
      case Verdict::kHeld:
        ++sum->held;
        break;
      case Verdict::kNotHeld:
        ++sum->not_held;
        break;
      case Verdict::kNotRun:
        ++sum->not_run;
        break;
      case Verdict::kNotMeasurable:
        ++sum->not_measurable;
        break;
    }
  }
  page->Add(absl::StrFormat(
      "</table><p class=\"tally\">%d held, %d did not hold, %d not run, %d not measurable.</p>"
      "</section>\n",
      sum->held, sum->not_held, sum->not_run, sum->not_measurable));
}

// ---- Figure 2 ---------------------------------------------------------------

constexpr char kFigure2Spec[] = R"vl("width":620,"height":320,
"title":"Steps per trial (mean over seeds, 95% Student-t band)",
"layer":[
 {"data":{"values":@DATA@},"layer":[
  {"mark":{"type":"area","opacity":0.18},"encoding":{
   "x":{"field":"trial","type":"quantitative","title":"trial (end of each 200-trial epoch)"},
   "y":{"field":"lo","type":"quantitative","title":"steps per trial"},"y2":{"field":"hi"},
   "color":{"field":"series","type":"nominal","title":"agent","sort":null}}},
  {"mark":{"type":"line","point":{"size":18}},"encoding":{
   "x":{"field":"trial","type":"quantitative"},
   "y":{"field":"mean","type":"quantitative"},
   "color":{"field":"series","type":"nominal","sort":null},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"mean","type":"quantitative","format":".2f"},{"field":"lo","type":"quantitative","format":".2f"},
    {"field":"hi","type":"quantitative","format":".2f"},{"field":"n","type":"quantitative"}]}}]},
 {"data":{"values":@OPT@},"mark":{"type":"rule","strokeDash":[8,3,2,3],"color":"black"},
  "encoding":{"y":{"field":"optimum","type":"quantitative"},
   "tooltip":[{"field":"label","type":"nominal"},{"field":"optimum","type":"quantitative","format":".4f"}]}}
])vl";

void RenderFigure2(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add("<section id=\"fig2\"><h2>Figure 2: learning curves on the hunting task</h2>\n");
  const Figure2Groups f2 = PickFigure2Groups(data);
  std::vector<int> groups;
  for (int g : {f2.flat_q, f2.cql, f2.mmrl}) {
    if (g >= 0) groups.push_back(g);
  }
  const std::string claim =
      "MMRL reaches near-optimal hunting within a few hundred trials, while flat Q-learning and "
      "modified CQ-L stay far from the theoretical optimum (dash-dotted) over 5000 trials.";
  if (groups.empty()) {
    page->FigureStart(claim,
                      "<b>not run</b>: no hunting runs of flat Q, CQ-L or MMRL with the "
                      "default configuration in this database.");
    page->FigureEnd();
    page->Add("</section>\n");
    return;
  }
  JsonWriter rows;
  rows.BeginArray();
  std::string note = "Series (default configuration, one curve per agent): ";
  std::set<std::string> optimum_labels;
  JsonWriter opt;
  opt.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    const std::string series =
        absl::StrFormat("%s (n=%d)", AgentName(group.agent), group.runs.size());
    absl::StrAppend(&note, H(GroupName(data, g)), "; ");
    const int bins = (group.trials + kHuntingEpoch - 1) / kHuntingEpoch;
    for (int b = 0; b < bins; ++b) {
      std::vector<double> v;
      for (int r : group.runs) {
        const RunAggregate& a = data.aggregates[r];
        if (b < static_cast<int>(a.bin_steps.size()) && !std::isnan(a.bin_steps[b]))
          v.push_back(a.bin_steps[b]);
      }
      const MeanInterval m = StudentTInterval(v);
      rows.BeginObject().Key("series").String(series);
      rows.Key("trial").Int(std::min(group.trials, (b + 1) * kHuntingEpoch));
      rows.Key("mean").Number(m.mean).Key("lo").Number(m.n > 1 ? m.lo : m.mean);
      rows.Key("hi").Number(m.n > 1 ? m.hi : m.mean).Key("n").Int(m.n).EndObject();
    }
    const double o = OptimumOf(data.runs[group.runs.front()]);
    const std::string label = absl::StrFormat("optimum %.4f", o);
    if (!std::isnan(o) && optimum_labels.insert(label).second) {
      opt.BeginObject().Key("optimum").Number(o, 8).Key("label").String(label).EndObject();
    }
  }
  rows.EndArray();
  opt.EndArray();
  absl::StrAppend(&note,
                  "the optimum is computed by dynamic programming (core/hunting/optimum.h) "
                  "from the runs' stored environment configuration");
  for (const std::string& l : optimum_labels) absl::StrAppend(&note, ": ", H(l));
  absl::StrAppend(&note, ".");
  for (int g : groups) {
    for (const GroupStats& s : stats) {
      if (s.group == g && s.t.n > 0) {
        absl::StrAppend(&note, "<br>", H(AgentName(data.groups[g].agent)), " final (trials ",
                        data.aggregates[data.groups[g].runs.front()].final_first, "-",
                        data.groups[g].trials, "): ", Num(s.t.mean, 2), " ",
                        IntervalText(s.t.lo, s.t.hi));
      }
    }
  }
  page->FigureStart(claim, note);
  page->Chart(Fill(kFigure2Spec, {{"DATA", rows.Take()}, {"OPT", opt.Take()}}));
  page->FigureEnd();
  page->Add("</section>\n");
}

// ---- Figure 3 ---------------------------------------------------------------

constexpr char kMapSpec[] = R"vl("title":@TITLE@,
"data":{"values":@DATA@},
"facet":{"column":{"field":"module","type":"nominal","title":null,"sort":null}},
"spec":{"width":130,"height":130,"layer":[
 {"mark":"rect","encoding":{
  "x":{"field":"x","type":"ordinal","sort":[-3,-2,-1,0,1,2,3],"title":"dx"},
  "y":{"field":"y","type":"ordinal","sort":[3,2,1,0,-1,-2,-3],"title":"dy"},
  "color":{"field":"v","type":"quantitative","title":@LEGEND@,"scale":{"scheme":"viridis"}},
  "tooltip":[{"field":"x","type":"ordinal"},{"field":"y","type":"ordinal"},
   {"field":"v","type":"quantitative","format":".3f"}]}}@MARK@]},
"resolve":{"scale":{"color":"shared"}})vl";

constexpr char kPreyMark[] = R"vl(,
 {"transform":[{"filter":"datum.x == 2 && datum.y == 1"}],
  "mark":{"type":"point","shape":"circle","size":260,"color":"#e4572e","strokeWidth":2.5},
  "encoding":{"x":{"field":"x","type":"ordinal","sort":[-3,-2,-1,0,1,2,3]},
   "y":{"field":"y","type":"ordinal","sort":[3,2,1,0,-1,-2,-3]}}})vl";

int Centred(int v) { return v > 3 ? v - 7 : v; }

void RenderFigure3(const ReportData& data, Page* page) {
  page->Add("<section id=\"fig3\"><h2>Figure 3: what each MMRL module learned</h2>\n");
  const std::string claim =
      "Each of the four modules specialises in one prey kind: its value function V_i (a) peaks on "
      "the cells from which that prey is caught in one step, and its prediction F_i(.|(2,1), stay) "
      "(b) puts the prey one diagonal step from the current position (2,1), circled.";
  const Figure3Check check = CheckFigure3(data);
  if (data.fig3_run < 0 || data.fig3.empty()) {
    page->FigureStart(claim, "<b>not run</b>: no MMRL hunting run with prediction snapshots.");
    page->FigureEnd();
    page->Add("</section>\n");
    return;
  }
  const RunInfo& run = data.runs[data.fig3_run];
  const RunAggregate& agg = data.aggregates[data.fig3_run];
  std::map<int, std::string> module_label;
  std::string note = absl::StrCat("Run ", H(run.run_key), run.sweep.empty() ? "" : " of sweep ",
                                  H(run.sweep), ", snapshot after trial ", data.fig3_trial, ". ");
  if (agg.specialisation) {
    const hunting::Specialisation& s = *agg.specialisation;
    absl::StrAppend(&note, "Prey kind of each module: argmax of its mean likelihood over trials ",
                    agg.final_first, "-", run.trials,
                    " (core/hunting/specialisation.h); one-to-one: ", s.one_to_one ? "yes" : "no",
                    ".");
    for (int i = 0; i < s.modules; ++i) {
      const int k = s.kind_of_module[i];
      module_label[i] = absl::StrFormat("module %d: %s (L=%.2f)", i + 1, hunting::kPreyNames[k],
                                        s.likelihood[i][k]);
    }
  }
  if (check.available) {
    int peaks = 0, values = 0;
    for (bool b : check.peak_ok) peaks += b;
    for (bool b : check.value_ok) values += b;
    absl::StrAppend(&note, "<br>Prediction peak at (2,1)+p_i with mass >= 0.9: ", peaks, "/",
                    check.peak_ok.size(), " modules. V_i maximal on its 5 one-step cells: ", values,
                    "/", check.value_ok.size(), ".");
  }
  page->FigureStart(claim, note);
  for (const char* kind_c : {"value", "prediction"}) {
    const std::string kind = kind_c;
    JsonWriter rows;
    rows.BeginArray();
    int arrays = 0;
    for (const SnapshotArray& a : data.fig3) {
      if (a.kind != kind || a.values.size() != static_cast<size_t>(hunting::kCells)) continue;
      ++arrays;
      auto it = module_label.find(a.module);
      const std::string label =
          it != module_label.end() ? it->second : absl::StrFormat("module %d", a.module + 1);
      for (int c = 0; c < hunting::kCells; ++c) {
        rows.BeginObject().Key("module").String(label);
        rows.Key("x").Int(Centred(hunting::CellX(c))).Key("y").Int(Centred(hunting::CellY(c)));
        rows.Key("v").Number(a.values[c], 4).EndObject();
      }
    }
    rows.EndArray();
    if (arrays == 0) continue;
    const bool pred = kind == "prediction";
    page->Chart(
        Fill(kMapSpec, {{"TITLE", JsonString(pred ? "(b) prediction F_i(. | (2,1), stay)"
                                                  : "(a) value V_i over relative positions")},
                        {"LEGEND", JsonString(pred ? "F_i" : "V_i")},
                        {"DATA", rows.Take()},
                        {"MARK", pred ? kPreyMark : ""}}));
  }
  page->FigureEnd();
  page->Add("</section>\n");
}

// ---- Figures 4-8 -----------------------------------------------------------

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

// "MLQC(2), 10 seeds x 100 trials [figure7]": a pendulum group in a legend.
std::string ShortGroupName(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  const int modules = data.runs[group.runs.front()].modules;
  return absl::StrCat(group.agent == "mlqc" ? absl::StrCat("MLQC(", modules, ")") : group.agent,
                      ", ", group.runs.size(), " seeds x ", group.trials, " trials",
                      group.sweep.empty() ? "" : " [", group.sweep, group.sweep.empty() ? "" : "]");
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

// ---- Robustness --------------------------------------------------------------

constexpr char kFinalsSpec[] = R"vl("width":520,"title":@TITLE@,
"data":{"values":@DATA@},
"encoding":{"y":{"field":"group","type":"nominal","title":null,"sort":null}},
"layer":[
 {"transform":[{"filter":"datum.kind == 'seed'"}],"mark":{"type":"point","opacity":0.45,"size":20},
  "encoding":{"x":{"field":"v","type":"quantitative","title":@XTITLE@,"scale":{"zero":false}},
   "color":{"field":"agent","type":"nominal"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],"mark":{"type":"rule","strokeWidth":2},
  "encoding":{"x":{"field":"lo","type":"quantitative"},"x2":{"field":"hi"},"color":{"value":"black"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],"mark":{"type":"tick","thickness":3,"color":"black"},
  "encoding":{"x":{"field":"v","type":"quantitative"},
   "tooltip":[{"field":"group","type":"nominal"},{"field":"v","type":"quantitative","format":".3f"},
    {"field":"lo","type":"quantitative","format":".3f"},{"field":"hi","type":"quantitative","format":".3f"}]}}
])vl";

void RenderRobustness(const ReportData& data, const std::vector<GroupStats>& stats,
                      const std::vector<Comparison>& comparisons, Page* page) {
  page->Add(
      "<section id=\"robustness\"><h2>Robustness across seeds</h2>\n<p>One row per (sweep, "
      "experiment, agent, configuration): the runs in it differ only by their seed. Final "
      "performance is the mean over the last fifth of each run's trials, then the mean over seeds "
      "with a 95% Student-t interval (n&minus;1 degrees of freedom) and a 95% percentile bootstrap "
      "interval (10 000 resamples, fixed seed). Trials to criterion: hunting, the end of the first "
      "200-trial epoch with mean steps &le; 10; pendulum, the first trial that starts 3 "
      "consecutive trials with upright_time &ge; 10 s. Its interval is the distribution-free "
      "order-statistic "
      "interval of the median (&ldquo;never&rdquo; when runs did not reach it). Rates k/n carry "
      "95% Wilson intervals. Specialised: the modules' prey kinds over the final window are a "
      "permutation of the four kinds (core/hunting/specialisation.h).</p>\n");
  if (stats.empty()) {
    page->Add("<p><b>not run</b>: no finished runs.</p></section>\n");
    return;
  }
  page->Add(
      "<div class=\"scroll\"><table><tr><th>sweep</th><th>experiment</th><th>agent</th>"
      "<th>configuration</th><th>n</th><th>final performance: mean [t 95%]</th>"
      "<th>bootstrap 95%</th><th>median trials to criterion [95%] (reached)</th>"
      "<th>success k/n [Wilson 95%]</th><th>specialised k/n [Wilson 95%]</th></tr>\n");
  for (const GroupStats& s : stats) {
    const Group& g = data.groups[s.group];
    const Metric metric = MetricOf(g.experiment);
    std::string criterion = "&ndash;";
    if (s.has_criterion) {
      criterion = absl::StrCat(Num(s.criterion.median, 0), " ",
                               IntervalText(s.criterion.lo, s.criterion.hi, 0), " (",
                               s.criterion_reached, "/", s.criterion.n, ")");
    }
    std::string success = "&ndash;";
    if (s.n > 0) {
      success =
          absl::StrCat(s.success, "/", s.n, " ", IntervalText(s.success_ci.lo, s.success_ci.hi),
                       "<br><small>", H(s.success_rule), "</small>");
    }
    std::string spec = "&ndash;";
    if (s.specialised >= 0) {
      spec =
          absl::StrCat(s.specialised, "/", s.spec_n, " ", IntervalText(s.spec_ci.lo, s.spec_ci.hi));
    }
    page->Add(absl::StrCat(
        "<tr><td>", H(g.sweep.empty() ? "(mmrl run)" : g.sweep), "</td><td>", H(g.experiment),
        "</td><td>", H(AgentName(g.agent)), "</td><td>", H(g.label), "</td><td>", g.runs.size(),
        "</td><td>", Num(s.t.mean), " ", IntervalText(s.t.lo, s.t.hi, 3), "<br><small>",
        H(metric.name), metric.lower_is_better ? " (lower is better)" : " (higher is better)",
        "</small></td><td>", IntervalText(s.bootstrap.lo, s.bootstrap.hi, 3), "</td><td>",
        criterion, "</td><td>", success, "</td><td>", spec, "</td></tr>\n"));
  }
  page->Add("</table></div>\n");

  page->Add(
      "<h3>MMRL against each baseline (Mann-Whitney U, two-sided)</h3>\n<p>Within each sweep and "
      "experiment, the final performance of every MMRL configuration against the best "
      "configuration (best mean) of each baseline agent with the same number of trials. U counts "
      "the (MMRL, baseline) pairs in "
      "which the MMRL run has the larger value (ties 1/2); p is exact when there are no ties and "
      "at most 60 runs, otherwise normal with tie and continuity corrections. Effect size: "
      "P(MMRL better) = probability that a random MMRL run beats a random baseline run (ties 1/2), "
      "and the rank-biserial correlation r = 2 P(MMRL better) &minus; 1 (+1: every MMRL run is "
      "better than every baseline run).</p>\n");
  if (comparisons.empty()) {
    page->Add("<p>No sweep holds both MMRL and a baseline.</p>\n");
  } else {
    page->Add(
        "<div class=\"scroll\"><table><tr><th>sweep</th><th>experiment</th><th>MMRL</th>"
        "<th>baseline</th><th>n1, n2</th><th>U</th><th>p</th><th>P(MMRL better)</th><th>r</th>"
        "</tr>\n");
    for (const Comparison& c : comparisons) {
      const Group& m = data.groups[c.mmrl_group];
      page->Add(absl::StrCat("<tr><td>", H(m.sweep.empty() ? "(mmrl run)" : m.sweep), "</td><td>",
                             H(m.experiment), "</td><td>", H(GroupName(data, c.mmrl_group, false)),
                             "</td><td>", H(GroupName(data, c.baseline_group, false)), "</td><td>",
                             c.test.n1, ", ", c.test.n2, "</td><td>", Num(c.test.u, 1), "</td><td>",
                             std::isnan(c.test.p) ? "&ndash;" : absl::StrFormat("%.3g", c.test.p),
                             c.test.exact ? " (exact)" : " (normal)", "</td><td>",
                             Num(c.p_mmrl_better, 2), "</td><td>", Num(2 * c.p_mmrl_better - 1, 2),
                             "</td></tr>\n"));
    }
    page->Add("</table></div>\n");
  }

  // One chart per experiment: each run's final value (at most kMaxRunPoints per
  // group), the mean and its t interval.
  std::vector<std::string> experiments;
  for (const Group& g : data.groups) {
    if (std::find(experiments.begin(), experiments.end(), g.experiment) == experiments.end())
      experiments.push_back(g.experiment);
  }
  for (const std::string& experiment : experiments) {
    JsonWriter rows;
    rows.BeginArray();
    int groups = 0;
    for (const GroupStats& s : stats) {
      const Group& g = data.groups[s.group];
      if (g.experiment != experiment || s.finals.empty()) continue;
      ++groups;
      const std::string name = GroupName(data, s.group);
      for (size_t k = 0; k < s.finals.size() && k < kMaxRunPoints; ++k) {
        const double v = s.finals[k];
        rows.BeginObject().Key("kind").String("seed").Key("group").String(name);
        rows.Key("agent").String(AgentName(g.agent)).Key("v").Number(v, 4).EndObject();
      }
      rows.BeginObject().Key("kind").String("mean").Key("group").String(name);
      rows.Key("agent").String(AgentName(g.agent)).Key("v").Number(s.t.mean, 5);
      rows.Key("lo").Number(s.t.n > 1 ? s.t.lo : s.t.mean, 5);
      rows.Key("hi").Number(s.t.n > 1 ? s.t.hi : s.t.mean, 5).EndObject();
    }
    rows.EndArray();
    if (groups == 0) continue;
    page->Chart(Fill(kFinalsSpec,
                     {{"TITLE", JsonString(absl::StrCat("Final performance per run (", experiment,
                                                        "), mean and 95% t interval"))},
                      {"XTITLE", JsonString(MetricOf(experiment).name)},
                      {"DATA", rows.Take()}}));
  }
  page->Add("</section>\n");
}

// ---- Sensitivity ------------------------------------------------------------

constexpr char kSensitivitySpec[] = R"vl("width":420,"height":240,"title":@TITLE@,
"data":{"values":@DATA@},
"encoding":{"x":{"field":"x","type":@XTYPE@,"title":@XTITLE@,"scale":@XSCALE@},
 "color":{"field":"series","type":"nominal","title":"agent / other settings","sort":null}},
"layer":[
 {"mark":{"type":"line","point":true},"encoding":{"y":{"field":"mean","type":"quantitative","title":@YTITLE@,"scale":{"zero":false}},
  "tooltip":[{"field":"series","type":"nominal"},{"field":"label","type":"nominal","title":"value"},
   {"field":"mean","type":"quantitative","format":".3f"},{"field":"lo","type":"quantitative","format":".3f"},
   {"field":"hi","type":"quantitative","format":".3f"},{"field":"n","type":"quantitative"}]}},
 {"mark":{"type":"rule"},"encoding":{"y":{"field":"lo","type":"quantitative"},"y2":{"field":"hi"}}}
])vl";

bool ParseDouble(const std::string& text, double* out) {
  char* end = nullptr;
  *out = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(*out);
}

void RenderSensitivity(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add(
      "<section id=\"sensitivity\"><h2>Sensitivity to the readings of the paper</h2>\n<p>For every "
      "parameter that a sweep varies, the final performance (mean over seeds, 95% Student-t "
      "interval) against its value, one line per agent and setting of the other parameters. "
      "These are the assumptions the paper does not fix (SPEC [A]); a claim that holds across "
      "them does not hang on one reading.</p>\n");
  // (sweep, experiment, key) -> series -> points
  struct Point {
    std::string label;
    double x = 0;
    bool numeric = false;
    const GroupStats* s = nullptr;
  };
  std::map<std::tuple<std::string, std::string, std::string>,
           std::map<std::string, std::vector<Point>>>
      panels;
  for (const GroupStats& s : stats) {
    const Group& g = data.groups[s.group];
    for (const auto& params : g.aliases) {
      for (const auto& [key, value] : params) {
        std::string others;
        for (const auto& [k2, v2] : params) {
          if (k2 != key) absl::StrAppend(&others, " ", k2, "=", v2);
        }
        Point p;
        p.label = value;
        p.numeric = ParseDouble(value, &p.x);
        p.s = &s;
        panels[{g.sweep, g.experiment, key}][absl::StrCat(AgentName(g.agent), others)].push_back(p);
      }
    }
  }
  int drawn = 0;
  for (auto& [panel, series] : panels) {
    const auto& [sweep, experiment, key] = panel;
    std::set<std::string> values;
    bool numeric = true, positive = true;
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& [name, points] : series) {
      for (const Point& p : points) {
        values.insert(p.label);
        numeric &= p.numeric;
        positive &= p.numeric && p.x > 0;
        if (p.numeric) {
          lo = std::min(lo, p.x);
          hi = std::max(hi, p.x);
        }
      }
    }
    if (values.size() < 2) continue;
    JsonWriter rows;
    rows.BeginArray();
    for (auto& [name, points] : series) {
      std::sort(points.begin(), points.end(), [](const Point& a, const Point& b) {
        return a.numeric && b.numeric ? a.x < b.x : a.label < b.label;
      });
      for (const Point& p : points) {
        rows.BeginObject().Key("series").String(name).Key("label").String(p.label);
        if (numeric) {
          rows.Key("x").Number(p.x, 8);
        } else {
          rows.Key("x").String(p.label);
        }
        rows.Key("mean").Number(p.s->t.mean, 5);
        rows.Key("lo").Number(p.s->t.n > 1 ? p.s->t.lo : p.s->t.mean, 5);
        rows.Key("hi").Number(p.s->t.n > 1 ? p.s->t.hi : p.s->t.mean, 5);
        rows.Key("n").Int(p.s->t.n).EndObject();
      }
    }
    rows.EndArray();
    const bool log = numeric && positive && hi / lo >= 10;
    ++drawn;
    page->Chart(
        Fill(kSensitivitySpec,
             {{"TITLE", JsonString(absl::StrCat(key, " (", sweep.empty() ? "mmrl run" : sweep, ", ",
                                                experiment, ")"))},
              {"XTYPE", numeric ? "\"quantitative\"" : "\"ordinal\""},
              {"XTITLE", JsonString(key)},
              {"XSCALE", log ? R"({"type":"log"})" : R"({"zero":false})"},
              {"YTITLE", JsonString(MetricOf(experiment).name)},
              {"DATA", rows.Take()}}));
  }
  if (drawn == 0) {
    page->Add(
        "<p><b>not run</b>: no sweep in this database varies a parameter (run "
        "sweeps/robustness.json).</p>\n");
  }
  page->Add("</section>\n");
}

constexpr char kStyle[] = R"vl(
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:24px auto;max-width:1200px;color:#222;padding:0 16px}
h1{font-size:1.6em;margin-bottom:4px}h2{border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:36px}
table{border-collapse:collapse;font-size:13px;margin:8px 0}th,td{border:1px solid #ddd;padding:4px 6px;text-align:left;vertical-align:top}
th{background:#f3f3f3}.held{background:#d9f2d9;font-weight:bold}.notheld{background:#f8d3d0;font-weight:bold}.notrun{background:#eee;color:#555}
.fig{display:flex;gap:20px;align-items:flex-start;flex-wrap:wrap}.claim{flex:0 0 260px;background:#f7f7fb;border-left:4px solid #6a6fb5;padding:8px 12px;font-size:14px}
.note{font-size:12px;color:#444}.charts{flex:1 1 640px}.chart{margin:6px 0 18px 0}.scroll{overflow-x:auto}.meta{color:#555;font-size:13px}
small{color:#666}.tally{font-weight:bold}
)vl";

constexpr char kPageScript[] = R"vl(
(function () {
  var divs = document.querySelectorAll('div.chart');
  var jobs = [];
  for (var i = 0; i < divs.length; ++i) {
    (function (div) {
      var spec = JSON.parse(document.getElementById(div.getAttribute('data-spec')).textContent);
      jobs.push(vegaEmbed(div, spec, {renderer: 'svg', actions: false}).catch(function (e) {
        console.error('chart ' + div.id + ' failed: ' + e);
        div.textContent = 'chart failed: ' + e;
      }));
    })(divs[i]);
  }
  Promise.all(jobs).then(function () { document.body.setAttribute('data-charts', 'done'); });
})();
)vl";

}  // namespace

std::string RenderReport(const ReportData& data, ReportSummary* summary) {
  ReportSummary local;
  ReportSummary* sum = summary != nullptr ? summary : &local;
  *sum = ReportSummary();
  const std::vector<GroupStats> stats = ComputeGroupStats(data);
  const std::vector<Comparison> comparisons = ComputeComparisons(data, stats);
  const std::vector<ClaimResult> claims = ComputeScorecard(data, stats);

  Page page;
  std::string sweeps;
  for (const std::string& s : data.sweeps)
    absl::StrAppend(&sweeps, sweeps.empty() ? "" : ", ", H(s));
  page.Add(absl::StrCat(
      "<h1>mmrl-farm report: Doya et al. 2002, multiple model-based RL</h1>\n<p class=\"meta\">"
      "Database <code>",
      H(data.db_path), "</code> (schema version ", data.schema_version, ")",
      data.sweep_filter ? absl::StrCat(", sweep <code>", H(*data.sweep_filter), "</code>") : "",
      ". Sweeps: ", sweeps.empty() ? "none" : sweeps, ". ", data.runs.size(), " finished runs in ",
      data.groups.size(), " configurations",
      data.runs_not_done > 0 ? absl::StrCat("; ", data.runs_not_done,
                                            " runs not finished (pending, running, failed or "
                                            "cancelled) are left out")
                             : "",
      data.duplicate_runs > 0
          ? absl::StrCat("; ", data.duplicate_runs,
                         " runs left out as exact repeats (same configuration and seed as a run "
                         "already counted, keyed under another parameter name)")
          : "",
      ".</p>\n"));
  RenderScorecard(claims, &page, sum);
  RenderFigure2(data, stats, &page);
  RenderFigure3(data, &page);
  RenderPendulum(data, &page);
  RenderRobustness(data, stats, comparisons, &page);
  RenderSensitivity(data, stats, &page);
  sum->charts = page.charts();

  int count = 0;
  const ChartAsset* assets = ChartAssets(&count);
  std::string libs_text;
  for (int i = 0; i < count; ++i) {
    absl::StrAppend(&libs_text, i ? ", " : "", std::string(assets[i].name), " ",
                    std::string(assets[i].version));
  }
  std::string out;
  out.reserve(page.body().size() + 900000);
  absl::StrAppend(
      &out,
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<title>mmrl-farm report</title>\n<style>",
      kStyle, "</style></head>\n<body>\n", page.body(),
      "<p class=\"meta\">Generated by <code>mmrl report</code>; charts drawn offline by ",
      libs_text, " (inlined).</p>\n");
  for (int i = 0; i < count; ++i) {
    out += "<script>";
    out.append(assets[i].script);
    out += "</script>\n";
  }
  absl::StrAppend(&out, "<script>", kPageScript, "</script>\n</body></html>\n");
  return out;
}

}  // namespace mmrl::dashboard
