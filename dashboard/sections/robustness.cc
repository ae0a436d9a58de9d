// Robustness across seeds: per group (sweep, experiment, agent,
// configuration) the final performance with Student-t and bootstrap
// intervals, trials to criterion, success and specialisation rates; the rank
// tests of every MMRL configuration against the best configuration of each
// baseline on the same environment; one chart of the final values per
// experiment. No scorecard rows.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "dashboard/stats.h"

namespace mmrl::dashboard {
namespace {

constexpr char kFinalsSpec[] = R"vl("width":520,"title":@TITLE@,
"data":{"values":@DATA@},
"encoding":{"y":{"field":"group","type":"nominal","title":null,"sort":null}},
"layer":[
 {"transform":[{"filter":"datum.kind == 'seed'"}],"mark":{"type":"point","opacity":0.45,"size":20},
  "encoding":{"x":{"field":"v","type":"quantitative","title":@XTITLE@,"scale":{"zero":false}},
   "color":{"field":"agent","type":"nominal","scale":@COLOURS@}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],"mark":{"type":"rule","strokeWidth":2},
  "encoding":{"x":{"field":"lo","type":"quantitative"},"x2":{"field":"hi"},"color":{"value":"black"}}},
 {"transform":[{"filter":"datum.kind == 'mean'"}],"mark":{"type":"tick","thickness":3,"color":"black"},
  "encoding":{"x":{"field":"v","type":"quantitative"},
   "tooltip":[{"field":"group","type":"nominal"},{"field":"v","type":"quantitative","format":".3f"},
    {"field":"lo","type":"quantitative","format":".3f"},{"field":"hi","type":"quantitative","format":".3f"}]}}
])vl";

// One row of the groups' table.
std::string GroupRow(const ReportData& data, const GroupStats& s) {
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
    success = absl::StrCat(s.success, "/", s.n, " ", IntervalText(s.success_ci.lo, s.success_ci.hi),
                           "<br><small>", H(s.success_rule), "</small>");
  }
  std::string spec = "&ndash;";
  if (s.specialised >= 0) {
    spec =
        absl::StrCat(s.specialised, "/", s.spec_n, " ", IntervalText(s.spec_ci.lo, s.spec_ci.hi));
  }
  return absl::StrCat(
      "<tr><td>", H(g.sweep.empty() ? "(mmrl run)" : g.sweep), "</td><td>", H(g.experiment),
      "</td><td>", H(AgentName(g.agent)), "</td><td>", H(g.label), "</td><td>", g.runs.size(),
      "</td><td>", Num(s.t.mean), " ", IntervalText(s.t.lo, s.t.hi, 3), "<br><small>",
      H(metric.name), metric.lower_is_better ? " (lower is better)" : " (higher is better)",
      "</small></td><td>", IntervalText(s.bootstrap.lo, s.bootstrap.hi, 3), "</td><td>", criterion,
      "</td><td>", success, "</td><td>", spec, "</td></tr>\n");
}

void RenderGroupsTable(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add(
      "<div class=\"scroll\"><table><tr><th>sweep</th><th>experiment</th><th>agent</th>"
      "<th>configuration</th><th>n</th><th>final performance: mean [t 95%]</th>"
      "<th>bootstrap 95%</th><th>median trials to criterion [95%] (reached)</th>"
      "<th>success k/n [Wilson 95%]</th><th>specialised k/n [Wilson 95%]</th></tr>\n");
  for (const GroupStats& s : stats) page->Add(GroupRow(data, s));
  page->Add("</table></div>\n");
}

// One row of the rank tests' table.
std::string ComparisonRow(const ReportData& data, const Comparison& c) {
  const Group& m = data.groups[c.mmrl_group];
  std::string env;
  for (const auto& [k, v] : m.env_diff) absl::StrAppend(&env, env.empty() ? "" : " ", k, "=", v);
  const RankTest& t = c.test;
  const bool exact = t.paired ? t.signed_rank.exact : t.mann_whitney.exact;
  // The rank-biserial r, signed so that +1 means MMRL always better.
  const bool lower = MetricOf(m.experiment).lower_is_better;
  const double r =
      t.paired ? (lower ? -t.signed_rank.r : t.signed_rank.r) : 2 * c.p_mmrl_better - 1;
  return absl::StrCat(
      "<tr><td>", H(m.sweep.empty() ? "(mmrl run)" : m.sweep), "</td><td>", H(m.experiment),
      "</td><td>", H(env.empty() ? "default" : env), "</td><td>",
      H(GroupName(data, c.mmrl_group, false)), "</td><td>",
      H(GroupName(data, c.baseline_group, false)), "</td><td>",
      t.paired ? "signed-rank (paired by seed)" : "Mann-Whitney (unpaired)", "</td><td>",
      t.paired ? absl::StrCat(t.signed_rank.n, " pairs")
               : absl::StrCat(t.mann_whitney.n1, ", ", t.mann_whitney.n2),
      "</td><td>",
      t.paired ? absl::StrCat("W+ = ", Num(t.signed_rank.w_plus, 1), " of ",
                              t.signed_rank.nonzero * (t.signed_rank.nonzero + 1) / 2)
               : absl::StrCat("U = ", Num(t.mann_whitney.u, 1)),
      "</td><td>", std::isnan(t.p) ? "&ndash;" : absl::StrFormat("%.3g", t.p),
      exact ? " (exact)" : " (normal)", "</td><td>", Num(c.p_mmrl_better, 2), "</td><td>",
      Num(r, 2), "</td></tr>\n");
}

void RenderComparisons(const ReportData& data, const std::vector<Comparison>& comparisons,
                       Page* page) {
  page->Add(
      "<h3>MMRL against each baseline (rank tests, two-sided)</h3>\n<p>Within each sweep, the "
      "final performance of every MMRL configuration against the best configuration (best mean) "
      "of each baseline agent that faces the same environment (every environment field equal; "
      "for the pendulum this includes the control cost R, as the reward r = &minus;cos theta "
      "&minus; R T^2/2 is on one scale only at one R) with the same number of trials. Runs with "
      "the same seed face the same prey kinds, starts and noise, so when the two configurations "
      "share at least 6 seeds the test is paired by seed: the Wilcoxon signed-rank test "
      "(Wilcoxon 1945) of the per-seed differences, zero differences dropped, exact when no "
      "|difference| ties, otherwise normal with tie and continuity corrections; P(MMRL better) is "
      "the share of seeds on which the MMRL run is the better (ties 1/2) and r the matched-pairs "
      "rank-biserial correlation; W+ is the sum of the ranks of the seeds on which the MMRL value "
      "is the larger (of n(n+1)/2 over the n nonzero pairs). With fewer common seeds the test is "
      "the unpaired Mann-Whitney U test (Mann and Whitney 1947) over all runs, exact when there "
      "are no ties and at most 60 runs; P(MMRL better) is then the probability that a random MMRL "
      "run beats a random baseline run (ties 1/2) and r = 2 P(MMRL better) &minus; 1. (6 pairs "
      "are the fewest with which a two-sided signed-rank test can reach p &lt; 0.05.)</p>\n");
  if (comparisons.empty()) {
    page->Add("<p>No sweep holds both MMRL and a baseline on the same environment.</p>\n");
  } else {
    page->Add(
        "<div class=\"scroll\"><table><tr><th>sweep</th><th>experiment</th><th>environment</th>"
        "<th>MMRL</th><th>baseline</th><th>test</th><th>n</th><th>statistic</th><th>p</th>"
        "<th>P(MMRL better)</th><th>r</th></tr>\n");
    for (const Comparison& c : comparisons) page->Add(ComparisonRow(data, c));
    page->Add("</table></div>\n");
  }
}

// One chart per experiment: each run's final value (at most kMaxRunPoints per
// group), the mean and its t interval.
void RenderFinals(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  std::vector<std::string> experiments;
  for (const Group& g : data.groups) {
    if (std::find(experiments.begin(), experiments.end(), g.experiment) == experiments.end())
      experiments.push_back(g.experiment);
  }
  for (const std::string& experiment : experiments) {
    JsonWriter rows;
    rows.BeginArray();
    int groups = 0;
    std::vector<std::string> keys;
    for (const GroupStats& s : stats) {
      const Group& g = data.groups[s.group];
      if (g.experiment != experiment || s.finals.empty()) continue;
      ++groups;
      const std::string name = GroupName(data, s.group);
      const std::string key = AgentKey(data, s.group);
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
      for (size_t k = 0; k < s.finals.size() && k < kMaxRunPoints; ++k) {
        const double v = s.finals[k];
        rows.BeginObject().Key("kind").String("seed").Key("group").String(name);
        rows.Key("agent").String(key).Key("v").Number(v, 4).EndObject();
      }
      rows.BeginObject().Key("kind").String("mean").Key("group").String(name);
      rows.Key("agent").String(key).Key("v").Number(s.t.mean, 5);
      rows.Key("lo").Number(s.t.n > 1 ? s.t.lo : s.t.mean, 5);
      rows.Key("hi").Number(s.t.n > 1 ? s.t.hi : s.t.mean, 5).EndObject();
    }
    rows.EndArray();
    if (groups == 0) continue;
    page->Chart(Fill(kFinalsSpec,
                     {{"TITLE", JsonString(absl::StrCat("Final performance per run (", experiment,
                                                        "), mean and 95% t interval"))},
                      {"XTITLE", JsonString(MetricOf(experiment).name)},
                      {"COLOURS", ColourScale(keys)},
                      {"DATA", rows.Take()}}));
  }
}

void Render(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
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
  RenderGroupsTable(data, stats, page);
  RenderComparisons(data, ComputeComparisons(data, stats), page);
  RenderFinals(data, stats, page);
  page->Add("</section>\n");
}

}  // namespace

const Section kRobustnessSection = {"robustness", nullptr, Render};

}  // namespace mmrl::dashboard
