// Sensitivity to the readings of the paper: for every parameter a sweep
// varies, the final performance (and for the pendulum the fraction of seeds
// that learned) against its value, one line per agent and setting of the
// other parameters. No scorecard rows.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "dashboard/html.h"
#include "dashboard/section.h"

namespace mmrl::dashboard {
namespace {

constexpr char kSensitivitySpec[] = R"vl("width":420,"height":240,"title":@TITLE@,
"data":{"values":@DATA@},
"encoding":{"x":{"field":"x","type":@XTYPE@,"title":@XTITLE@,"scale":@XSCALE@},
 "color":{"field":"agent","type":"nominal","title":"agent","sort":null,"scale":@COLOURS@},
 "detail":{"field":"series","type":"nominal"}},
"layer":[
 {"mark":{"type":"line","point":true},"encoding":{"y":{"field":"mean","type":"quantitative","title":@YTITLE@,"scale":@YSCALE@},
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

// A group's final performance at one value of the swept parameter.
struct Point {
  std::string label;
  double x = 0;
  bool numeric = false;
  const GroupStats* s = nullptr;
  std::string agent;  // palette key
};
// (sweep, experiment, key) -> series -> points
using Panels = std::map<std::tuple<std::string, std::string, std::string>,
                        std::map<std::string, std::vector<Point>>>;

Panels CollectPanels(const ReportData& data, const std::vector<GroupStats>& stats) {
  Panels panels;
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
        p.agent = AgentKey(data, s.group, /*by_modules=*/false);
        panels[{g.sweep, g.experiment, key}][absl::StrCat(AgentName(g.agent), others)].push_back(p);
      }
    }
  }
  return panels;
}

// The rows of one panel's chart: final performance, or with `rate` the
// fraction of seeds that learned.
std::string PanelRows(std::map<std::string, std::vector<Point>>& series, bool numeric, bool rate,
                      std::vector<std::string>* keys_out) {
  JsonWriter rows;
  rows.BeginArray();
  std::vector<std::string>& keys = *keys_out;
  for (auto& [name, points] : series) {
    std::sort(points.begin(), points.end(), [](const Point& a, const Point& b) {
      return a.numeric && b.numeric ? a.x < b.x : a.label < b.label;
    });
    for (const Point& p : points) {
      if (std::find(keys.begin(), keys.end(), p.agent) == keys.end()) keys.push_back(p.agent);
      rows.BeginObject().Key("series").String(name).Key("label").String(p.label);
      rows.Key("agent").String(p.agent);
      if (numeric) {
        rows.Key("x").Number(p.x, 8);
      } else {
        rows.Key("x").String(p.label);
      }
      if (rate) {
        const double k = p.s->n > 0 ? static_cast<double>(p.s->success) / p.s->n : NAN;
        rows.Key("mean").Number(k, 5);
        rows.Key("lo").Number(p.s->n > 0 ? p.s->success_ci.lo : k, 5);
        rows.Key("hi").Number(p.s->n > 0 ? p.s->success_ci.hi : k, 5);
        rows.Key("n").Int(p.s->n).EndObject();
      } else {
        rows.Key("mean").Number(p.s->t.mean, 5);
        rows.Key("lo").Number(p.s->t.n > 1 ? p.s->t.lo : p.s->t.mean, 5);
        rows.Key("hi").Number(p.s->t.n > 1 ? p.s->t.hi : p.s->t.mean, 5);
        rows.Key("n").Int(p.s->t.n).EndObject();
      }
    }
  }
  rows.EndArray();
  return rows.Take();
}

// One panel: a chart per measure; returns the number of charts drawn.
int RenderPanel(const std::tuple<std::string, std::string, std::string>& panel,
                std::map<std::string, std::vector<Point>>& series, Page* page) {
  int drawn = 0;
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
  if (values.size() < 2) return 0;
  // Final performance; for the pendulum also the rate of learned seeds.
  const bool rates = experiment == "pendulum";
  for (const bool rate : {false, true}) {
    if (rate && !rates) continue;
    std::vector<std::string> keys;
    const std::string rows = PanelRows(series, numeric, rate, &keys);
    const bool log = numeric && positive && hi / lo >= 10;
    ++drawn;
    page->Chart(Fill(kSensitivitySpec,
                     {{"TITLE", JsonString(absl::StrCat(
                                    key, " (", sweep.empty() ? "mmrl run" : sweep, ", ", experiment,
                                    ")", rate ? ": learned seeds, Wilson 95%" : ""))},
                      {"XTYPE", numeric ? "\"quantitative\"" : "\"ordinal\""},
                      {"XTITLE", JsonString(key)},
                      {"XSCALE", log ? R"({"type":"log"})" : R"({"zero":false})"},
                      {"YTITLE", JsonString(rate ? "learned within 100 trials (k/n)"
                                                 : MetricOf(experiment).name)},
                      {"YSCALE", rate ? R"({"domain":[0,1]})" : R"({"zero":false})"},
                      {"COLOURS", ColourScale(keys)},
                      {"DATA", rows}}));
  }
  return drawn;
}

void Render(const ReportData& data, const std::vector<GroupStats>& stats, Page* page) {
  page->Add(
      "<section id=\"sensitivity\"><h2>Sensitivity to the readings of the paper</h2>\n<p>For every "
      "parameter that a sweep varies, the final performance (mean over seeds, 95% Student-t "
      "interval) against its value, one line per agent and setting of the other parameters; "
      "for the pendulum also the fraction of seeds that learned within 100 trials (3 consecutive "
      "trials with upright_time &ge; 10 s) with its Wilson 95% interval. "
      "These are the assumptions the paper does not fix (SPEC [A]); a claim that holds across "
      "them does not hang on one reading.</p>\n");
  Panels panels = CollectPanels(data, stats);
  int drawn = 0;
  for (auto& [panel, series] : panels) drawn += RenderPanel(panel, series, page);
  if (drawn == 0) {
    page->Add(
        "<p><b>not run</b>: no sweep in this database varies a parameter (run "
        "sweeps/robustness.json).</p>\n");
  }
  page->Add("</section>\n");
}

}  // namespace

const Section kSensitivitySection = {"sensitivity", nullptr, Render};

}  // namespace mmrl::dashboard
