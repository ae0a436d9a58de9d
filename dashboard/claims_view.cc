#include "dashboard/claims_view.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "dashboard/html.h"
#include "dashboard/page.h"
#include "dashboard/stats.h"
#include "runner/claim_spec.h"

namespace mmrl::dashboard {
namespace {

constexpr std::string_view kFigurePrefix = "figure";
constexpr double kStepOverlap = 0.05;

// The digits of `s` from `at` on (advances `at`); "" if none.
std::string Digits(std::string_view s, size_t* at) {
  const size_t begin = *at;
  while (*at < s.size() && std::isdigit(static_cast<unsigned char>(s[*at]))) ++*at;
  return std::string(s.substr(begin, *at - begin));
}

// The colours of a step's own verdict (the page's .held / .notheld hues,
// darker for a mark; opaque, and each step overlaps the next by kStepOverlap
// seeds, so that a hundred steps show no antialiasing seams between them) and
// of the rule the claim is decided against.
constexpr char kHistorySpec[] = R"vl("width":170,"height":80,
"config":{"axis":{"labelFontSize":9,"titleFontSize":10}},
"layer":[
 {"data":{"values":@STEPS@},"mark":{"type":"rect"},
  "encoding":{"x":{"field":"x0","type":"quantitative","title":"seeds used",
    "scale":{"domain":@XDOMAIN@,"nice":false},"axis":{"tickMinStep":1,"format":"d"}},
   "x2":{"field":"x1"},
   "y":{"field":"lo","type":"quantitative","title":@YTITLE@,"scale":{"zero":false}},
   "y2":{"field":"hi"},
   "color":{"field":"verdict","type":"nominal","legend":null,
    "scale":{"domain":["held","did not hold","undecided"],"range":["#a5cfac","#e4a5a3","#c7c8e8"]}},
   "tooltip":[{"field":"seeds","type":"quantitative","title":"seeds used"},
    {"field":"seed","type":"quantitative","title":"seed added"},
    {"field":"lo","type":"quantitative","format":".4g"},
    {"field":"hi","type":"quantitative","format":".4g"},
    {"field":"verdict","type":"nominal","title":"own verdict (claim's alpha)"}]}},
 {"data":{"values":@BOUNDS@},"mark":{"type":"rule","strokeDash":[4,3],"color":"#222","strokeWidth":1.2},
  "encoding":{"y":{"field":"b","type":"quantitative"},
   "tooltip":[{"field":"label","type":"nominal","title":"decided against"}]}}
])vl";

// The y axis's title: short, the chart is small.
std::string AxisTitle(const stats::Claim& c) {
  switch (c.method) {
    case stats::Method::kRate:
      return "rate";
    case stats::Method::kBettingMean:
    case stats::Method::kEmpiricalBernsteinMean:
      return "mean";
    case stats::Method::kSign:
      return "q = P(A better)";
    case stats::Method::kMeanDifference:
      return c.higher_is_better ? "mean A - B" : "mean B - A";
  }
  return "";
}

}  // namespace

std::string FigureOfSweep(std::string_view sweep) {
  if (sweep.substr(0, kFigurePrefix.size()) == kFigurePrefix) {
    size_t at = kFigurePrefix.size();
    const std::string first = Digits(sweep, &at);
    if (!first.empty()) {
      if (at + 1 < sweep.size() && sweep[at] == '-') {
        size_t to = at + 1;
        const std::string last = Digits(sweep, &to);
        if (!last.empty() && to == sweep.size()) return absl::StrCat("Figures ", first, "-", last);
      }
      return absl::StrCat("Figure ", first);
    }
  }
  return absl::StrCat("sweep ", std::string(sweep));
}

int FigureNumberOfSweep(std::string_view sweep) {
  if (sweep.substr(0, kFigurePrefix.size()) != kFigurePrefix) return -1;
  size_t at = kFigurePrefix.size();
  const std::string digits = Digits(sweep, &at);
  if (digits.empty() || digits.size() > 6) return -1;
  return std::stoi(digits);
}

stats::Verdict ShownVerdict(const claims::ClaimResult& c) {
  return c.status.ok() ? c.family_verdict : stats::Verdict::kUndecided;
}

std::string TierText(v1::Claim::Tier tier) {
  switch (tier) {
    case v1::Claim::FLOOR:
      return "floor";
    case v1::Claim::GOAL:
      return "goal";
    case v1::Claim::PAPER_WORDS:
      return "the paper's words";
    default:
      return "user";
  }
}

std::vector<FigureTally> TallyByFigure(const std::vector<claims::SweepClaims>& sweeps) {
  std::vector<FigureTally> out;
  std::map<std::string, size_t> index;
  for (const claims::SweepClaims& s : sweeps) {
    for (const claims::ClaimResult& c : s.claims) {
      const std::string figure = FigureOfSweep(s.sweep);
      auto [it, inserted] = index.emplace(figure, out.size());
      if (inserted) {
        FigureTally t;
        t.figure = figure;
        t.number = FigureNumberOfSweep(s.sweep);
        out.push_back(std::move(t));
      }
      FigureTally& t = out[it->second];
      t.claims.push_back(&c);
      switch (ShownVerdict(c)) {
        case stats::Verdict::kHeld:
          ++t.held;
          break;
        case stats::Verdict::kDidNotHold:
          ++t.not_held;
          break;
        case stats::Verdict::kUndecided:
          ++t.undecided;
          break;
      }
    }
  }
  // Named figures by number, then the other sweeps in store order.
  std::stable_sort(out.begin(), out.end(), [](const FigureTally& a, const FigureTally& b) {
    const int na = a.number < 0 ? std::numeric_limits<int>::max() : a.number;
    const int nb = b.number < 0 ? std::numeric_limits<int>::max() : b.number;
    return na < nb;
  });
  return out;
}

double SmallestDetectableEffectOf(const claims::ClaimResult& c, double alpha, double power) {
  const int n = static_cast<int>(c.seeds.size());
  if (n < 2) return std::numeric_limits<double>::quiet_NaN();
  if (runner::IsTwoArm(c.claim.relation())) return SmallestDetectableEffect(n, n, alpha, power);
  return (StudentTQuantile(1 - alpha / 2, n - 1) + StudentTQuantile(power, n - 1)) /
         std::sqrt(static_cast<double>(n));
}

std::string HistoryChartSpec(const claims::ClaimResult& c) {
  if (c.history.empty()) return "";
  JsonWriter steps;
  steps.BeginArray();
  for (const claims::SeedStep& s : c.history) {
    steps.BeginObject();
    steps.Key("seeds").Int(s.seeds);
    steps.Key("seed").Int(s.seed);
    steps.Key("x0").Number(static_cast<double>(s.seeds) - 0.5);
    steps.Key("x1").Number(static_cast<double>(s.seeds) + 0.5 + kStepOverlap);
    steps.Key("lo").Number(s.interval.lo);
    steps.Key("hi").Number(s.interval.hi);
    steps.Key("verdict").String(stats::VerdictName(s.verdict));
    steps.EndObject();
  }
  steps.EndArray();
  JsonWriter bounds;
  bounds.BeginArray();
  for (double b : claims::DecisionBoundaries(c.stats_claim)) {
    bounds.BeginObject();
    bounds.Key("b").Number(b);
    bounds.Key("label").String(
        absl::StrCat(claims::ParameterText(c.stats_claim), " = ", JsonNumber(b, 4)));
    bounds.EndObject();
  }
  bounds.EndArray();
  JsonWriter domain;
  domain.BeginArray()
      .Number(0.5)
      .Number(static_cast<double>(c.history.back().seeds) + 0.5)
      .EndArray();
  return Fill(kHistorySpec, {{"STEPS", steps.Take()},
                             {"BOUNDS", bounds.Take()},
                             {"XDOMAIN", domain.Take()},
                             {"YTITLE", JsonString(AxisTitle(c.stats_claim))}});
}

}  // namespace mmrl::dashboard
