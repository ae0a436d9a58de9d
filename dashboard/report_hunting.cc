// The scorecard and the hunting task's figures (2 and 3) of the report page.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/hunting/hunting_env.h"
#include "dashboard/analysis.h"
#include "dashboard/html.h"
#include "dashboard/page.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {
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

namespace {

constexpr char kFigure2Spec[] = R"vl("width":620,"height":320,
"title":"Steps per trial (mean over seeds, 95% Student-t band)",
"layer":[
 {"data":{"values":@DATA@},"layer":[
  {"mark":{"type":"area","opacity":0.18},"encoding":{
   "x":{"field":"trial","type":"quantitative","title":"trial (end of each 200-trial epoch)"},
   "y":{"field":"lo","type":"quantitative","title":"steps per trial"},"y2":{"field":"hi"},
   "color":{"field":"series","type":"nominal","title":"agent","sort":null,"scale":@COLOURS@}}},
  {"mark":{"type":"line","point":{"size":18}},"encoding":{
   "x":{"field":"trial","type":"quantitative"},
   "y":{"field":"mean","type":"quantitative"},
   "color":{"field":"series","type":"nominal","sort":null,"scale":@COLOURS@},
   "tooltip":[{"field":"series","type":"nominal"},{"field":"trial","type":"quantitative"},
    {"field":"mean","type":"quantitative","format":".2f"},{"field":"lo","type":"quantitative","format":".2f"},
    {"field":"hi","type":"quantitative","format":".2f"},{"field":"n","type":"quantitative"}]}}]},
 {"data":{"values":@OPT@},"mark":{"type":"rule","strokeDash":[8,3,2,3],"color":"black"},
  "encoding":{"y":{"field":"optimum","type":"quantitative"},
   "tooltip":[{"field":"label","type":"nominal"},{"field":"optimum","type":"quantitative","format":".4f"}]}}
])vl";

}  // namespace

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
  std::vector<std::string> keys;
  std::set<std::string> optimum_labels;
  JsonWriter opt;
  opt.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    const std::string series = AgentKey(data, g);
    keys.push_back(series);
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
  page->Chart(Fill(kFigure2Spec,
                   {{"DATA", rows.Take()}, {"OPT", opt.Take()}, {"COLOURS", ColourScale(keys)}}));
  page->FigureEnd();
  page->Add("</section>\n");
}

// ---- Figure 3 ---------------------------------------------------------------

namespace {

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

}  // namespace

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

}  // namespace mmrl::dashboard
