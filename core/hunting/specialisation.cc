#include "core/hunting/specialisation.h"

#include <algorithm>

namespace mmrl::hunting {

Specialisation MeasureSpecialisation(const std::vector<TrialMetrics>& trials, int first, int last) {
  Specialisation s;
  first = std::max(first, 1);
  last = std::min(last, static_cast<int>(trials.size()));
  if (first > last) return s;
  s.modules = static_cast<int>(trials[first - 1].likelihood.size());
  if (s.modules == 0) return s;
  s.likelihood.assign(s.modules, {});
  std::array<int, kNumPreyKinds> count{};
  for (int t = first; t <= last; ++t) {
    const TrialMetrics& m = trials[t - 1];
    if (m.steps == 0 || static_cast<int>(m.likelihood.size()) != s.modules) continue;
    if (m.condition < 0 || m.condition >= kNumPreyKinds) continue;
    ++count[m.condition];
    for (int i = 0; i < s.modules; ++i) s.likelihood[i][m.condition] += m.likelihood[i];
  }
  for (int i = 0; i < s.modules; ++i) {
    for (int p = 0; p < kNumPreyKinds; ++p) {
      s.likelihood[i][p] = count[p] > 0 ? s.likelihood[i][p] / count[p] : 0.0;
    }
  }
  return SpecialisationOf(std::move(s.likelihood));
}

Specialisation SpecialisationOf(std::vector<std::array<double, kNumPreyKinds>> likelihood) {
  Specialisation s;
  s.modules = static_cast<int>(likelihood.size());
  s.likelihood = std::move(likelihood);
  if (s.modules == 0) return s;
  std::array<int, kNumPreyKinds> taken{};
  s.min_own_likelihood = 1;
  for (int i = 0; i < s.modules; ++i) {
    const auto& row = s.likelihood[i];
    const int kind = static_cast<int>(std::max_element(row.begin(), row.end()) - row.begin());
    s.kind_of_module.push_back(kind);
    ++taken[kind];
    s.min_own_likelihood = std::min(s.min_own_likelihood, row[kind]);
  }
  s.one_to_one = s.modules == kNumPreyKinds &&
                 std::all_of(taken.begin(), taken.end(), [](int k) { return k == 1; });
  return s;
}

}  // namespace mmrl::hunting
