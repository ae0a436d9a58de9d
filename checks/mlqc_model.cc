#include "checks/mlqc_model.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "core/pendulum/mlqc_snapshot.h"
#include "core/pendulum/pendulum_env.h"

namespace mmrl::checks {

std::optional<ModuleModel> ReadModuleModel(int module, std::span<const double> v,
                                           const ControlCost& cost) {
  namespace mm = pendulum::mlqc_model;
  if (v.size() != static_cast<size_t>(mm::kLength)) return std::nullopt;
  // The entries the Figure 5 band reads: theta_c, a21, a22, b, k and the
  // reward weights on 1, t, t^2 and T^2.
  for (int i : std::initializer_list<int>{mm::kThetaC, mm::kA21, mm::kA22, mm::kB, mm::kK,
                                          mm::kWr + 0, mm::kWr + 1, mm::kWr + 3, mm::kWr + 6}) {
    if (!std::isfinite(v[i])) return std::nullopt;
  }
  const pendulum::MlqcModelView view(v);
  ModuleModel m;
  m.module = module;
  m.theta_c = view.theta_c();
  m.a21 = view.a21();
  m.a22 = view.a22();
  m.b = view.b();
  m.k = view.k();
  for (int j = 0; j < mm::kRewardWeights; ++j) m.w[j] = view.w_r(j);
  m.centre_theta = view.centre_theta();
  m.ctrl_valid = view.ctrl_valid();
  m.p01 = view.p01();
  m.p11 = view.p11();
  m.R = cost.learn_r || !(cost.task_R > 0) ? std::max(-2 * m.w[6], 1e-3) : cost.task_R;
  m.q_tt = -2 * m.w[3];
  if (m.q_tt > 0) m.peak = pendulum::WrapAngle(m.theta_c - m.w[1] / (2 * m.w[3]));
  if (m.ctrl_valid && std::isfinite(m.p01) && std::isfinite(m.p11)) {
    // A - B K = [[0, 1], [c, d]]: lambda^2 - d lambda - c = 0.
    const double c = m.a21 - m.b * m.b / m.R * m.p01;
    const double d = m.a22 - m.b * m.b / m.R * m.p11;
    const double disc = d * d + 4 * c;
    m.cl_max_re = disc > 0 ? 0.5 * (d + std::sqrt(disc)) : 0.5 * d;
  }
  return m;
}

bool IsBottomModule(const ModuleModel& m) {
  return m.a21 >= -12 && m.a21 <= -4 && m.q_tt < 0 && m.cl_max_re > 0;
}

double PeakOffPi(const ModuleModel& m) { return std::abs(pendulum::WrapAngle(m.peak - M_PI)); }

bool IsTopModule(const ModuleModel& m, double tau) {
  return m.a21 >= 4 && m.a21 <= 12 && m.q_tt > 0 && PeakOffPi(m) <= 0.5 &&
         m.cl_max_re < 1 / (2 * tau);
}

Figure5Seed CheckFigure5(std::span<const ModuleModel> models, double tau) {
  Figure5Seed s;
  s.modules = static_cast<int>(models.size());
  for (const ModuleModel& m : models) {
    s.bottom += IsBottomModule(m) ? 1 : 0;
    s.top += IsTopModule(m, tau) ? 1 : 0;
  }
  s.ok = s.bottom > 0 && s.top > 0;
  if (!models.empty()) {
    const auto by_a21 = [](const ModuleModel& a, const ModuleModel& b) { return a.a21 < b.a21; };
    const auto [lo, hi] = std::minmax_element(models.begin(), models.end(), by_a21);
    s.lowest = static_cast<int>(lo - models.begin());
    s.highest = static_cast<int>(hi - models.begin());
  }
  return s;
}

}  // namespace mmrl::checks
