// Figure 3: per-module value and prediction maps (7x7, centred on the hunter)
// of the MMRL run with the latest snapshot, labelled with the prey kind each
// module specialised in; the scorecard rows of SPEC 8's Fig. 3 checks.
#include "dashboard/sections/fig3.h"

#include <map>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "checks/spec8.h"
#include "core/hunting/hunting_env.h"
#include "dashboard/analysis.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

Figure3Check CheckFigure3(const ReportData& data) {
  return CheckFigure3Maps(data, data.fig3_run, data.fig3);
}

Figure3Check CheckFigure3Maps(const ReportData& data, int run,
                              const std::vector<SnapshotArray>& arrays) {
  Figure3Check c;
  if (run < 0) return c;
  const RunAggregate& agg = data.aggregates[run];
  if (!agg.specialisation) return c;
  const hunting::Specialisation& s = *agg.specialisation;
  std::map<int, const SnapshotArray*> value, prediction;
  for (const SnapshotArray& a : arrays) {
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
    c.peak_at.push_back(peak.at_expected);
    c.peak_ok.push_back(peak.ok());
    const checks::ValueTop5 top = checks::CheckValueMap(kind, value[i]->values);
    c.value_top5.push_back(top.one_step);
    c.value_ok.push_back(top.ok());
  }
  return c;
}

namespace {

// SPEC 8 checks Figure 3 on one run; over every seed of its study the report
// also gives the share of modules that pass, with a Wilson interval (Wilson
// 1927), per seed the count. [A] held when the share is >= 0.9: SPEC 8 sets
// no band across seeds.
void AppendAcrossSeedsClaims(const ReportData& data, std::vector<ClaimResult>* out) {
  ClaimResult peak{"Fig. 3b",
                   "Across the seeds of the Figure 3 study, each module's prediction model puts "
                   "the prey one diagonal step along its own kind.",
                   "share of modules (all seeds) with argmax at (2,1) + p_i and probability "
                   ">= 0.9 is >= 0.9 ([A]: SPEC 8 checks one run)",
                   "", Verdict::kNotRun};
  ClaimResult value{"Fig. 3a",
                    "Across the seeds of the Figure 3 study, each module's value function peaks "
                    "where its prey is caught in one step.",
                    "share of modules (all seeds) whose 5 highest cells of V_i are {h - p_i} is "
                    ">= 0.9 ([A]: SPEC 8 checks one run)",
                    "", Verdict::kNotRun};
  peak.keys = {"figure3/fig3b-prediction-modules"};
  value.keys = {"figure3/fig3a-value-modules"};
  int modules = 0, peak_at = 0, peak_ok = 0, value_ok = 0, seeds = 0;
  std::string per_seed;
  for (const ReportData::RunSnapshots& rs : data.fig3_seeds) {
    const Figure3Check c = CheckFigure3Maps(data, rs.run, rs.arrays);
    if (!c.available) continue;
    ++seeds;
    int p = 0, v = 0;
    for (size_t i = 0; i < c.peak_ok.size(); ++i) {
      p += c.peak_ok[i] ? 1 : 0;
      v += c.value_ok[i] ? 1 : 0;
      peak_at += c.peak_at[i] ? 1 : 0;
    }
    modules += static_cast<int>(c.peak_ok.size());
    peak_ok += p;
    value_ok += v;
    absl::StrAppend(&per_seed, per_seed.empty() ? "" : ", ", "seed ", data.runs[rs.run].seed, ": ",
                    p, "/", v);
  }
  if (modules > 0) {
    const std::string where =
        absl::StrFormat("%d seeds of %s", seeds, GroupLabel(data, data.runs[data.fig3_run].group));
    const Interval pi = WilsonInterval(peak_ok, modules), vi = WilsonInterval(value_ok, modules);
    const Interval ai = WilsonInterval(peak_at, modules);
    peak.measured = absl::StrFormat(
        "%d/%d modules = %.2f (Wilson 95%% [%.2f, %.2f]); peak at (2,1) + p_i whatever its "
        "probability: %d/%d = %.2f [%.2f, %.2f]; over %s",
        peak_ok, modules, static_cast<double>(peak_ok) / modules, pi.lo, pi.hi, peak_at, modules,
        static_cast<double>(peak_at) / modules, ai.lo, ai.hi, where);
    value.measured = absl::StrFormat(
        "%d/%d modules = %.2f (Wilson 95%% [%.2f, %.2f]); per seed (prediction/value ok of "
        "4): %s",
        value_ok, modules, static_cast<double>(value_ok) / modules, vi.lo, vi.hi, per_seed);
    peak.verdict = HeldIf(peak_ok >= 0.9 * modules);
    value.verdict = HeldIf(value_ok >= 0.9 * modules);
  }
  out->push_back(peak);
  out->push_back(value);
}

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                  std::vector<ClaimResult>* out) {
  const Figure3Check f3 = CheckFigure3(data);
  {
    ClaimResult c{"Fig. 3b",
                  "Each module's prediction model F_i(.|(2,1), stay) puts the prey one "
                  "diagonal step along its own kind.",
                  "every module: argmax at (2,1) + p_i with probability >= 0.9", "",
                  Verdict::kNotRun};
    c.keys = {"figure3/fig3b-prediction-every-seed"};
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
      c.verdict = HeldIf(ok == static_cast<int>(f3.peak_ok.size()));
    }
    out->push_back(c);
  }
  ClaimResult c{"Fig. 3a",
                "Each module's value function peaks where its prey is caught in one "
                "step.",
                "every module: top-5 cells of V_i = {h - p_i : h in actions}", "",
                Verdict::kNotRun};
  c.keys = {"figure3/fig3a-value-every-seed"};
  if (f3.available) {
    int ok = 0;
    std::string counts;
    for (size_t i = 0; i < f3.value_ok.size(); ++i) {
      ok += f3.value_ok[i] ? 1 : 0;
      counts += absl::StrFormat("%s%s %d", i ? ", " : "", hunting::kPreyNames[f3.kind_of_module[i]],
                                f3.value_top5[i]);
    }
    c.measured = absl::StrFormat("%d/%d modules (one-step cells among the 5 highest: %s)", ok,
                                 f3.value_ok.size(), counts);
    c.verdict = HeldIf(ok == static_cast<int>(f3.value_ok.size()));
  }
  out->push_back(c);
  AppendAcrossSeedsClaims(data, out);
}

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

// The note beside the maps: the run, each module's prey kind, the checks.
std::string Note(const ReportData& data, std::map<int, std::string>* module_label) {
  const RunInfo& run = data.runs[data.fig3_run];
  const RunAggregate& agg = data.aggregates[data.fig3_run];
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
      (*module_label)[i] = absl::StrFormat("module %d: %s (L=%.2f)", i + 1, hunting::kPreyNames[k],
                                           s.likelihood[i][k]);
    }
  }
  const Figure3Check check = CheckFigure3(data);
  if (check.available) {
    int peaks = 0, values = 0;
    for (bool b : check.peak_ok) peaks += b;
    for (bool b : check.value_ok) values += b;
    absl::StrAppend(&note, "<br>Prediction peak at (2,1)+p_i with mass >= 0.9: ", peaks, "/",
                    check.peak_ok.size(), " modules. V_i maximal on its 5 one-step cells: ", values,
                    "/", check.value_ok.size(), ".");
  }
  return note;
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add("<section id=\"fig3\"><h2>Figure 3: what each MMRL module learned</h2>\n");
  const std::string claim =
      "Each of the four modules specialises in one prey kind: its value function V_i (a) peaks on "
      "the cells from which that prey is caught in one step, and its prediction F_i(.|(2,1), stay) "
      "(b) puts the prey one diagonal step from the current position (2,1), circled.";
  if (data.fig3_run < 0 || data.fig3.empty()) {
    page->FigureStart(claim, "<b>not run</b>: no MMRL hunting run with prediction snapshots.");
    page->FigureEnd();
    page->Add("</section>\n");
    return;
  }
  std::map<int, std::string> module_label;
  page->FigureStart(claim, Note(data, &module_label));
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

}  // namespace

const Section kFigure3Section = {"fig3", AppendClaims, Render};

}  // namespace mmrl::dashboard
