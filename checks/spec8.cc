#include "checks/spec8.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/hunting/hunting_env.h"

namespace mmrl::checks {

double LearningTrial(std::span<const double> upright) {
  int streak = 0;
  for (size_t k = 0; k < upright.size(); ++k) {
    streak = upright[k] >= kSuccessSeconds ? streak + 1 : 0;
    if (streak >= kSuccessStreak) return static_cast<double>(k + 2 - kSuccessStreak);
  }
  return std::numeric_limits<double>::infinity();
}

double SuccessFraction(std::span<const double> upright, int first, int last,
                       std::span<const int> conditions, int condition) {
  double sum = 0;
  int n = 0;
  for (int k = std::max(1, first); k <= last && k <= static_cast<int>(upright.size()); ++k) {
    if (!conditions.empty() &&
        (k > static_cast<int>(conditions.size()) || conditions[k - 1] != condition))
      continue;
    if (std::isnan(upright[k - 1])) continue;
    sum += upright[k - 1] >= kSuccessSeconds ? 1 : 0;
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

SignSplit SplitOfA21(std::span<const double> a21) {
  SignSplit s;
  for (double a : a21) {
    s.negative += a < 0 ? 1 : 0;
    s.positive += a > 0 ? 1 : 0;
  }
  return s;
}

RegimeCoverage CoverageOfA21(std::span<const double> a21) {
  RegimeCoverage c;
  for (double a : a21) {
    const double abs_a = std::abs(a);
    const int sign = a > 0 ? 1 : 0;
    if (abs_a >= 4 && abs_a <= 14) c.has[sign] = true;
    if (abs_a >= 0.3 && abs_a <= 2.5) c.has[2 + sign] = true;
  }
  return c;
}

std::string RegimeCoverage::missing() const {
  const char* names[4] = {"short bottom", "short top", "long bottom", "long top"};
  std::string out;
  for (int k = 0; k < 4; ++k) {
    if (has[k]) continue;
    if (!out.empty()) out += ", ";
    out += names[k];
  }
  return out;
}

bool BNotCollapsed(double largest_b) { return largest_b >= kBNotCollapsed; }

PredictionPeak CheckPredictionMap(int kind, std::span<const double> f) {
  const hunting::Move p = hunting::kPreyMoves[kind];
  PredictionPeak out{};
  out.cell = static_cast<int>(std::max_element(f.begin(), f.end()) - f.begin());
  out.mass = f[out.cell];
  out.at_expected = out.cell == hunting::CellIndex(2 + p.dx, 1 + p.dy);
  return out;
}

ValueTop5 CheckValueMap(int kind, std::span<const double> v) {
  const hunting::Move p = hunting::kPreyMoves[kind];
  // The five cells from which module i's prey is caught in one step: d = h - p.
  std::set<int> expected;
  for (const hunting::Move& h : hunting::kActions)
    expected.insert(hunting::CellIndex(h.dx - p.dx, h.dy - p.dy));
  std::vector<int> order(v.size());
  for (size_t k = 0; k < v.size(); ++k) order[k] = static_cast<int>(k);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return v[a] > v[b]; });
  ValueTop5 out;
  for (size_t k = 0; k < 5 && k < order.size(); ++k)
    out.one_step += static_cast<int>(expected.count(order[k]));
  out.top1_one_step = !order.empty() && expected.count(order[0]) > 0;
  return out;
}

}  // namespace mmrl::checks
