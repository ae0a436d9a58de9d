// Across seeds as the field now reports it (Agarwal, Schwarzer, Castro,
// Courville, Bellemare 2021, NeurIPS, "Deep reinforcement learning at the edge
// of the statistical precipice"; issue 12 item 4): per comparison of the
// robustness section (every MMRL configuration against the best configuration
// of each baseline on the same task), the interquartile mean of each side with
// its percentile-bootstrap interval over seeds, the probability of improvement
// with its stratified-bootstrap interval, and the smallest effect the seeds
// used can detect; per task of a figure's sweep, performance profiles (the
// share of runs at least as good as each threshold) and, where trials to
// criterion exist, the share of seeds that have learned by trial k (runs that
// never learned stay in the denominator), each with its DKW band. No
// scorecard rows.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/html.h"
#include "dashboard/section.h"

namespace mmrl::dashboard {
namespace {

constexpr int kResamples = 2000;               // rliable's per-curve-point default
constexpr uint64_t kBootstrapSeed = 20020601;  // recorded on the page
constexpr size_t kMaxGroupsPerChart = 8;
constexpr int kMaxChartsPerKind = 6;

// A profile (or learned-by-k) line: x, the share, and its DKW band.
constexpr char kProfileSpec[] = R"vl("width":440,"height":220,"title":@TITLE@,
"layer":[
 {"data":{"values":@DATA@},"mark":{"type":"area","opacity":0.12,"interpolate":"step-after"},
  "encoding":{"x":{"field":"x","type":"quantitative","title":@XTITLE@,"scale":{"reverse":@REVERSE@}},
   "y":{"field":"lo","type":"quantitative"},"y2":{"field":"hi"},
   "color":{"field":"agent","type":"nominal","legend":null,"scale":@COLOURS@},
   "detail":{"field":"group","type":"nominal"}}},
 {"data":{"values":@DATA@},"mark":{"type":"line","interpolate":"step-after","strokeWidth":1.8},
  "encoding":{"x":{"field":"x","type":"quantitative","scale":{"reverse":@REVERSE@}},
   "y":{"field":"share","type":"quantitative","title":@YTITLE@,"scale":{"domain":[0,1]}},
   "color":{"field":"agent","type":"nominal","title":"agent","scale":@COLOURS@},
   "detail":{"field":"group","type":"nominal"},
   "tooltip":[{"field":"group","type":"nominal"},{"field":"x","type":"quantitative","format":".3f"},
    {"field":"share","type":"quantitative","format":".2f"}]}}
])vl";

const GroupStats* Find(const std::vector<GroupStats>& stats, int group) {
  for (const GroupStats& s : stats) {
    if (s.group == group) return &s;
  }
  return nullptr;
}

std::string Cell(double v, const Interval& ci, int digits = 3) {
  if (std::isnan(v)) return "n/a";
  return absl::StrCat(Num(v, digits), " ", IntervalText(ci.lo, ci.hi, digits));
}

// The finals of a group's runs with a usable value.
std::vector<double> Finals(const GroupStats& s) {
  std::vector<double> v;
  for (double x : s.finals) {
    if (!std::isnan(x)) v.push_back(x);
  }
  return v;
}

std::string ComparisonRow(const ReportData& data, const std::vector<GroupStats>& stats,
                          const Comparison& c) {
  const GroupStats* m = Find(stats, c.mmrl_group);
  const GroupStats* b = Find(stats, c.baseline_group);
  if (m == nullptr || b == nullptr) return "";
  const std::vector<double> x = Finals(*m), y = Finals(*b);
  const bool lower = MetricOf(data.groups[c.mmrl_group].experiment).lower_is_better;
  // P(MMRL better): of the values, with the metric's direction.
  std::vector<double> xs = x, ys = y;
  if (lower) {
    for (double& v : xs) v = -v;
    for (double& v : ys) v = -v;
  }
  const Improvement poi = ProbabilityOfImprovement(xs, ys, 0.95, kResamples, kBootstrapSeed);
  const double d = SmallestDetectableEffect(static_cast<int>(x.size()), static_cast<int>(y.size()));
  const Group& g = data.groups[c.mmrl_group];
  return absl::StrCat(
      "<tr><td>", H(g.sweep.empty() ? "(mmrl run)" : g.sweep), "</td><td>",
      H(GroupName(data, c.mmrl_group, false)), "</td><td>",
      H(GroupName(data, c.baseline_group, false)), "</td><td>", x.size(), ", ", y.size(),
      "</td><td>",
      Cell(InterquartileMean(x), BootstrapIqmInterval(x, 0.95, kResamples, kBootstrapSeed)),
      "</td><td>",
      Cell(InterquartileMean(y), BootstrapIqmInterval(y, 0.95, kResamples, kBootstrapSeed)),
      "</td><td>", Cell(poi.p, poi.ci, 2), "</td><td>", std::isnan(d) ? "n/a" : Num(d, 2),
      "</td></tr>\n");
}

// The tasks of the figures' sweeps (sweep, env_key, trials) with 2 to
// kMaxGroupsPerChart groups of at least 3 runs each, the sweeps named
// "figure..." first.
std::vector<std::vector<int>> ProfileSets(const ReportData& data,
                                          const std::vector<GroupStats>& stats) {
  std::map<std::tuple<bool, std::string, std::string, int>, std::vector<int>> sets;
  for (const GroupStats& s : stats) {
    const Group& g = data.groups[s.group];
    if (g.env_key.empty() || Finals(s).size() < 3) continue;
    const bool figure = g.sweep.rfind("figure", 0) == 0;
    sets[{!figure, g.sweep, g.env_key, g.trials}].push_back(s.group);
  }
  std::vector<std::vector<int>> out;
  for (const auto& [key, groups] : sets) {
    if (groups.size() >= 2 && groups.size() <= kMaxGroupsPerChart) out.push_back(groups);
  }
  return out;
}

// Appends one group's step line: (x_k, share_k) at each of its sorted values,
// the share being share_of(k) of n, with the DKW band.
void AppendSteps(const std::string& group, const std::string& agent,
                 const std::vector<std::pair<double, double>>& points, int n, JsonWriter* w) {
  const double eps = DkwHalfWidth(n);
  for (const auto& [x, share] : points) {
    w->BeginObject().Key("group").String(group).Key("agent").String(agent);
    w->Key("x").Number(x, 5).Key("share").Number(share, 4);
    w->Key("lo").Number(std::max(0.0, share - eps), 4);
    w->Key("hi").Number(std::min(1.0, share + eps), 4).EndObject();
  }
}

void RenderProfile(const ReportData& data, const std::vector<GroupStats>& stats,
                   const std::vector<int>& groups, Page* page) {
  const Group& first = data.groups[groups.front()];
  const Metric metric = MetricOf(first.experiment);
  JsonWriter w;
  w.BeginArray();
  std::vector<std::string> keys;
  for (int g : groups) {
    const GroupStats* s = Find(stats, g);
    if (s == nullptr) continue;
    std::vector<double> v = Finals(*s);
    // Better first: ascending steps (lower is better), descending reward.
    std::sort(v.begin(), v.end());
    if (!metric.lower_is_better) std::reverse(v.begin(), v.end());
    std::vector<std::pair<double, double>> points;
    for (size_t k = 0; k < v.size(); ++k) {
      if (k + 1 < v.size() && v[k + 1] == v[k]) continue;  // the last of equal values
      points.emplace_back(v[k], static_cast<double>(k + 1) / v.size());
    }
    const std::string key = AgentKey(data, g);
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
    AppendSteps(GroupName(data, g, false), key, points, static_cast<int>(v.size()), &w);
  }
  w.EndArray();
  page->Chart(
      Fill(kProfileSpec,
           {{"TITLE", JsonString(absl::StrCat("Performance profile: ", first.experiment, " [",
                                              first.sweep, "], ", first.trials, " trials"))},
            {"XTITLE", JsonString(absl::StrCat("threshold tau on the ", metric.name))},
            {"YTITLE", JsonString("share of runs at least as good as tau")},
            {"REVERSE", metric.lower_is_better ? "false" : "true"},
            {"COLOURS", ColourScale(keys)},
            {"DATA", w.Take()}}));
}

// The share of seeds that have reached the criterion by trial k (a run that
// never did stays in n); false if no group of the set has a criterion.
bool RenderLearnedByK(const ReportData& data, const std::vector<GroupStats>& stats,
                      const std::vector<int>& groups, Page* page) {
  JsonWriter w;
  w.BeginArray();
  std::vector<std::string> keys;
  bool any = false;
  for (int g : groups) {
    const GroupStats* s = Find(stats, g);
    if (s == nullptr || !s->has_criterion) continue;
    std::vector<double> L;
    for (int r : data.groups[g].runs) {
      const double l = data.aggregates[r].trials_to_criterion;
      if (!std::isnan(l)) L.push_back(l);
    }
    if (L.empty()) continue;
    any = true;
    std::sort(L.begin(), L.end());
    const int T = data.groups[g].trials;
    std::vector<std::pair<double, double>> points = {{1.0, 0.0}};
    for (size_t k = 0; k < L.size(); ++k) {
      if (!std::isfinite(L[k])) break;
      if (k + 1 < L.size() && L[k + 1] == L[k]) continue;
      points.emplace_back(L[k], static_cast<double>(k + 1) / L.size());
    }
    points.emplace_back(T, points.back().second);
    const std::string key = AgentKey(data, g);
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
    AppendSteps(GroupName(data, g, false), key, points, static_cast<int>(L.size()), &w);
  }
  w.EndArray();
  if (!any) return false;
  const Group& first = data.groups[groups.front()];
  page->Chart(Fill(kProfileSpec,
                   {{"TITLE", JsonString(absl::StrCat("Seeds learned by trial k: ",
                                                      first.experiment, " [", first.sweep, "]"))},
                    {"XTITLE", JsonString("trial k")},
                    {"YTITLE", JsonString("share of seeds with trials to criterion <= k")},
                    {"REVERSE", "false"},
                    {"COLOURS", ColourScale(keys)},
                    {"DATA", w.Take()}}));
  return true;
}

void Render(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add(absl::StrFormat(
      "<section id=\"seeds\"><h2>Across seeds, as the field reports it</h2>\n<p>The summaries "
      "Agarwal et al. (2021, NeurIPS, &ldquo;Deep reinforcement learning at the edge of the "
      "statistical precipice&rdquo;) ask for, beside the tables above. IQM: the interquartile "
      "mean of the runs' final performance (the middle half of the seeds, the boundary seeds "
      "weighted by their share), with a 95%% percentile bootstrap interval over seeds (%d "
      "resamples, seed %d). P(MMRL better): the probability that a random MMRL run beats a "
      "random baseline run (ties 1/2), with a 95%% bootstrap interval resampling each side "
      "(%d resamples, seed %d). Smallest d: the smallest standardised effect (Cohen's d) a "
      "two-sided t test at 0.05 detects with 80%% power with these seeds (Colas, Sigaud, "
      "Oudeyer 2018): effects below it can be missed. Profiles: the share of runs at least as "
      "good as each threshold, and the share of seeds that have learned by trial k (seeds "
      "that never learned stay in the denominator), with 95%% Dvoretzky-Kiefer-Wolfowitz "
      "bands (Massart 1990) that hold for every threshold at once.</p>\n",
      kResamples, kBootstrapSeed, kResamples, kBootstrapSeed));
  const std::vector<Comparison> comparisons = ComputeComparisons(data, stats);
  if (comparisons.empty()) {
    page->Add("<p>No sweep holds both MMRL and a baseline on the same environment.</p>\n");
  } else {
    std::string table =
        "<div class=\"scroll\"><table><tr><th>sweep</th><th>MMRL</th><th>baseline</th>"
        "<th>n</th><th>IQM MMRL [95%]</th><th>IQM baseline [95%]</th>"
        "<th>P(MMRL better) [95%]</th><th>smallest d</th></tr>\n";
    for (const Comparison& c : comparisons) table += ComparisonRow(data, stats, c);
    page->Add(table + "</table></div>\n");
  }
  int profiles = 0, learned = 0;
  for (const std::vector<int>& groups : ProfileSets(data, stats)) {
    if (profiles < kMaxChartsPerKind) {
      RenderProfile(data, stats, groups, page);
      ++profiles;
    }
    if (learned < kMaxChartsPerKind && RenderLearnedByK(data, stats, groups, page)) ++learned;
  }
  page->Add("</section>\n");
}

}  // namespace

const Section kSeedsSection = {"seeds", nullptr, Render};

}  // namespace mmrl::dashboard
