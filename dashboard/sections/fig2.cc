// Figure 2: steps per trial in 200-trial epochs (mean over seeds, 95%
// Student-t band) of flat Q, CQ-L and MMRL and the computed optimum; the
// scorecard rows of SPEC 8's Fig. 2 bands and of Sec. 4.1's specialisation.
#include "dashboard/sections/fig2.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {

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
    int* slot = group.agent == "flat-q"     ? &f.flat_q
                : group.agent == "cql"      ? &f.cql
                : group.agent == "mmrl"     ? &f.mmrl
                : group.agent == "oracle-q" ? &f.oracle_q
                                            : nullptr;
    if (slot != nullptr && better(static_cast<int>(g), *slot)) *slot = static_cast<int>(g);
  }
  return f;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

std::string MeanCi(const GroupStats& s, int digits = 2) { return FormatMeanInterval(s.t, digits); }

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

// The stats of Figure 2's groups (nullptr where there is none).
struct Figure2Stats {
  Figure2Groups groups;
  const GroupStats *mmrl = nullptr, *flat = nullptr, *cql = nullptr, *oracle = nullptr;
};
Figure2Stats StatsOfFigure2(const ReportData& data, const std::vector<GroupStats>& stats) {
  Figure2Stats f;
  f.groups = PickFigure2Groups(data);
  f.mmrl = f.groups.mmrl >= 0 ? StatsOf(stats, f.groups.mmrl) : nullptr;
  f.flat = f.groups.flat_q >= 0 ? StatsOf(stats, f.groups.flat_q) : nullptr;
  f.cql = f.groups.cql >= 0 ? StatsOf(stats, f.groups.cql) : nullptr;
  f.oracle = f.groups.oracle_q >= 0 ? StatsOf(stats, f.groups.oracle_q) : nullptr;
  return f;
}

bool Usable(const GroupStats* s) { return s != nullptr && s->t.n > 0; }

// MMRL near the optimum, and fast.
void AppendMmrlClaims(const ReportData& data, const Figure2Stats& f,
                      std::vector<ClaimResult>* out) {
  const GroupStats* mmrl = f.mmrl;
  {
    ClaimResult c{"Fig. 2",
                  "MMRL learns to catch the prey in close to the minimal number of steps.",
                  "optimum <= F_MMRL <= 6.0 (F: mean steps over the last fifth of the trials)", "",
                  Verdict::kNotRun};
    c.keys = {"figure2/mmrl-near-optimum", "figure2/mmrl-above-optimum"};
    if (Usable(mmrl)) {
      const Group& g = data.groups[f.groups.mmrl];
      const double opt = OptimumOf(data.runs[g.runs.front()]);
      c.measured = absl::StrFormat("F_MMRL = %s; optimum %s", MeanCi(*mmrl), Fmt(opt, 4));
      c.band = absl::StrFormat("%s <= F_MMRL <= 6.0 (F: mean steps over trials %d-%d)", Fmt(opt, 2),
                               data.aggregates[g.runs.front()].final_first, g.trials);
      c.verdict = HeldIf(mmrl->t.mean >= opt - 1e-9 && mmrl->t.mean <= 6.0);
      if (Usable(f.oracle)) {  // what inferring the prey kind costs
        absl::StrAppendFormat(&c.measured,
                              "; Q-learning told the prey kind (oracle-q): F = %s, so inferring "
                              "the kind costs MMRL %s steps per trial",
                              MeanCi(*f.oracle), Fmt(mmrl->t.mean - f.oracle->t.mean, 2));
      }
    }
    out->push_back(c);
  }
  ClaimResult c{"Fig. 2", "MMRL learns fast: its curve drops within the first few hundred trials.",
                "epoch 2 (trials 201-400) mean steps <= 10", "", Verdict::kNotRun};
  c.keys = {"figure2/mmrl-learns-fast"};
  if (Usable(mmrl) && data.groups[f.groups.mmrl].trials >= 2 * kHuntingEpoch) {
    int n = 0;
    const double e2 = MeanOfBin(data, f.groups.mmrl, 1, &n);
    c.measured = absl::StrFormat("epoch 2 mean = %s (n=%d)", Fmt(e2, 2), n);
    c.verdict = HeldIf(e2 <= 10);
  }
  out->push_back(c);
}

// Flat Q and CQ-L far from the optimum; CQ-L not significantly better than
// flat Q, and of the same order.
void AppendBaselineClaims(const ReportData& data, const Figure2Stats& f,
                          std::vector<ClaimResult>* out) {
  const GroupStats *mmrl = f.mmrl, *flat = f.flat, *cql = f.cql;
  for (const auto& [base, name] : {std::make_pair(flat, "flat Q"), std::make_pair(cql, "CQ-L")}) {
    ClaimResult c{
        "Fig. 2", absl::StrFormat("%s stays far from the optimum, well above MMRL.", name),
        absl::StrFormat("F_%s >= 2 F_MMRL", std::string(name) == "flat Q" ? "flatQ" : "CQL"), "",
        Verdict::kNotRun};
    c.keys = {std::string(name) == "flat Q" ? "figure2/flatq-far-from-mmrl"
                                            : "figure2/cql-far-from-mmrl"};
    if (Usable(mmrl) && Usable(base)) {
      c.measured = absl::StrFormat("F = %s vs F_MMRL = %s; ratio %s", MeanCi(*base),
                                   Fmt(mmrl->t.mean, 2), Fmt(base->t.mean / mmrl->t.mean, 2));
      c.verdict = HeldIf(base->t.mean >= 2 * mmrl->t.mean);
    }
    out->push_back(c);
  }
  {
    // SPEC 8 (revised): a ratio band cannot show "not significantly better";
    // the verdict is the two-sided rank test at the study's seeds.
    ClaimResult c{"Fig. 2", "CQ-L is not significantly better than flat Q-learning.",
                  "two-sided rank test of the per-seed F, paired by seed where the seeds match "
                  "(Wilcoxon 1945 signed-rank; else Mann-Whitney 1947): held only if p >= 0.05",
                  "", Verdict::kNotRun};
    c.keys = {"figure2/cql-not-better-than-flatq"};
    if (Usable(flat) && Usable(cql)) {
      const RankTest t = CompareGroups(data, f.groups.cql, f.groups.flat_q);
      c.measured = absl::StrFormat("%s; F_CQL %s F_flatQ on %.0f%% of %s", t.Describe(),
                                   t.a < 0.5 ? "<" : ">=", 100 * (t.a < 0.5 ? 1 - t.a : t.a),
                                   t.paired ? "seeds" : "run pairs");
      c.verdict = std::isnan(t.p) ? Verdict::kNotMeasurable : HeldIf(t.p >= 0.05);
    }
    out->push_back(c);
  }
  ClaimResult c{"Fig. 2", "CQ-L and flat Q-learning perform on the same order.",
                "0.5 <= F_CQL / F_flatQ <= 1.5 (\"same order of magnitude\")", "",
                Verdict::kNotRun};
  c.keys = {"figure2/cql-flatq-same-order-low", "figure2/cql-flatq-same-order-high"};
  if (Usable(flat) && Usable(cql)) {
    const double ratio = cql->t.mean / flat->t.mean;
    c.measured = absl::StrFormat("ratio %s (F_CQL = %s, F_flatQ = %s)", Fmt(ratio, 2),
                                 Fmt(cql->t.mean, 2), Fmt(flat->t.mean, 2));
    c.verdict = HeldIf(ratio >= 0.5 && ratio <= 1.5);
  }
  out->push_back(c);
}

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& stats,
                  std::vector<ClaimResult>* out) {
  const Figure2Stats f = StatsOfFigure2(data, stats);
  AppendMmrlClaims(data, f, out);
  AppendBaselineClaims(data, f, out);
  const GroupStats* mmrl = f.mmrl;
  ClaimResult c{"Sec. 4.1", "The four MMRL modules specialise one-to-one in the four prey kinds.",
                ">= 80% of MMRL runs one-to-one (SPEC 8: 8/10)", "", Verdict::kNotRun};
  c.keys = {"figure2/mmrl-specialised"};
  if (Usable(mmrl) && mmrl->spec_n > 0) {
    c.measured = absl::StrFormat("%d/%d runs one-to-one (Wilson 95%% [%s, %s])", mmrl->specialised,
                                 mmrl->spec_n, Fmt(mmrl->spec_ci.lo, 2), Fmt(mmrl->spec_ci.hi, 2));
    c.verdict = HeldIf(mmrl->specialised >= 0.8 * mmrl->spec_n);
  }
  out->push_back(c);
}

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

// The chart's rows: per group and epoch the mean steps over seeds and its
// 95% Student-t interval; the optimum of each group's environment into `opt`.
std::string CurveRows(const ReportData& data, const std::vector<int>& groups,
                      std::set<std::string>* optimum_labels, JsonWriter* opt) {
  JsonWriter rows;
  rows.BeginArray();
  for (int g : groups) {
    const Group& group = data.groups[g];
    const std::string series = AgentKey(data, g);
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
    if (!std::isnan(o) && optimum_labels->insert(label).second) {
      opt->BeginObject().Key("optimum").Number(o, 8).Key("label").String(label).EndObject();
    }
  }
  rows.EndArray();
  return rows.Take();
}

void Render(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add("<section id=\"fig2\"><h2>Figure 2: learning curves on the hunting task</h2>\n");
  const Figure2Groups f2 = PickFigure2Groups(data);
  std::vector<int> groups;
  for (int g : {f2.flat_q, f2.cql, f2.mmrl, f2.oracle_q}) {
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
  std::string note = "Series (default configuration, one curve per agent): ";
  std::vector<std::string> keys;
  for (int g : groups) {
    keys.push_back(AgentKey(data, g));
    absl::StrAppend(&note, H(GroupName(data, g)), "; ");
  }
  std::set<std::string> optimum_labels;
  JsonWriter opt;
  opt.BeginArray();
  std::string rows = CurveRows(data, groups, &optimum_labels, &opt);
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
  page->Chart(
      Fill(kFigure2Spec,
           {{"DATA", std::move(rows)}, {"OPT", opt.Take()}, {"COLOURS", ColourScale(keys)}}));
  page->FigureEnd();
  page->Add("</section>\n");
}

}  // namespace

const Section kFigure2Section = {"fig2", AppendClaims, Render};

}  // namespace mmrl::dashboard
