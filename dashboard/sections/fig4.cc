// Figure 4: the per-step trace of an MLQC(2) run (its run key, hence its
// seed, on the page): the (theta, omega) trajectory and theta, the torque and
// lambda_i against time. Drawn, not scored: its scorecard row says so (SPEC 8
// sets no band).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/pendulum/pendulum_env.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {
namespace {

// Panel (b)'s angle: from the top, so that holding the pendulum up draws 0.
constexpr char kUprightPanel[] = "wrap(theta - pi) (rad, 0 = upright)";

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                  std::vector<ClaimResult>* out) {
  ClaimResult p{"Fig. 4",
                "A trained 2-module MLQC swings up with a handover of responsibility from the "
                "bottom to the top module.",
                "see SPEC 6 (no band in SPEC 8)", "", Verdict::kNotRun};
  if (HasPendulum(data)) {
    p.measured = "pendulum data present: drawn below, not scored (SPEC 8 sets no band)";
    p.verdict = Verdict::kNotMeasurable;
  }
  out->push_back(p);
}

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

// The note beside the trace: which run and trial, the stride, the columns.
std::string TraceNote(const ReportData& data, size_t stride) {
  const ReportData::Trace& tr = *data.trace;
  const RunInfo& run = data.runs[tr.run];
  const size_t steps = tr.data.size() / tr.columns.size();
  std::string note = absl::StrCat("Trace of trial ", tr.trial, " of run ", H(run.run_key),
                                  run.sweep.empty() ? "" : " of sweep ", H(run.sweep), " (", steps,
                                  " steps, every ");
  absl::StrAppend(&note, stride, " drawn). Columns: ");
  for (size_t c = 0; c < tr.columns.size(); ++c)
    absl::StrAppend(&note, c ? ", " : "", H(tr.columns[c]));
  absl::StrAppend(&note,
                  ". The trial starts from the run's start rule (SPEC 4), not necessarily "
                  "from (0, 0.1).");
  return note;
}

// The two charts of a trace whose columns t, theta and omega are at ct, cth, com.
void RenderTrace(const ReportData::Trace& tr, size_t stride, int ct, int cth, int com, int cu,
                 Page* page) {
  const size_t cols = tr.columns.size();
  const size_t steps = tr.data.size() / cols;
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
    // wrap(theta - pi): 0 at the top, so that a balanced pendulum is a flat line
    // at 0 instead of a square wave between +pi and -pi.
    time.BeginObject().Key("panel").String(kUprightPanel).Key("series").String("theta");
    time.Key("t").Number(row[ct], 4);
    time.Key("v").Number(pendulum::WrapAngle(row[cth] - M_PI), 4).EndObject();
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
  const size_t cols = tr.columns.size();
  const size_t steps = tr.data.size() / cols;
  auto col = [&](const std::string& name) -> int {
    for (size_t c = 0; c < cols; ++c) {
      if (tr.columns[c] == name) return static_cast<int>(c);
    }
    return -1;
  };
  const int ct = col("t"), cth = col("theta"), com = col("omega"), cu = col("torque");
  const size_t stride = std::max<size_t>(1, (steps + kMaxSnapshotPoints - 1) / kMaxSnapshotPoints);
  page->FigureStart(claim, TraceNote(data, stride));
  if (ct < 0 || cth < 0 || com < 0) {
    page->Add("<p>The trace lacks t, theta or omega: nothing to draw.</p>");
    page->FigureEnd();
    return;
  }
  RenderTrace(tr, stride, ct, cth, com, cu, page);
  page->FigureEnd();
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add("<section id=\"fig4\"><h2>Figure 4: swing-up trajectory</h2>\n");
  if (!HasPendulum(data)) {
    page->FigureStart("A trained 2-module MLQC swings the pendulum up.", kNoPendulumText);
    page->FigureEnd();
  } else {
    RenderFigure4(data, page);
  }
  page->Add("</section>\n");
}

}  // namespace

const Section kFigure4Section = {"fig4", AppendClaims, Render};

}  // namespace mmrl::dashboard
