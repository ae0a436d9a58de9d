// One MLQC module's model read from a "model" snapshot, and SPEC 8's Figure 5
// band on it (bottom and top modules, Figures 5 and 6).
//
// The snapshot layout, 23 values per module, is core's
// (core/pendulum/mlqc_snapshot.h: mlqc_model offsets, MlqcModelView); this is
// the one reader of it that the report (dashboard/) and the experiment tests
// (tests/experiments/) share.
//
// R_i, the control cost of the controller in use, comes from the run's
// resolved configuration, as core's MlqcAgent::Ri does: the task's R
// (PendulumConfig.control_cost) unless learn_r, then max(-2 w_TT, 1e-3). A
// configuration without control_cost (task_R 0) reads w_TT too, which MLQC
// holds at -R/2 when R is not learned.
//
// Pure functions, thread-safe.
#pragma once

#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace mmrl::checks {

// Where R_i comes from: the run's resolved configuration.
struct ControlCost {
  double task_R = 0;     // PendulumConfig.control_cost (eq 47); 0: not stored
  bool learn_r = false;  // MlqcConfig.learn_r: R_i learned from the T^2 feature
};

struct ModuleModel {
  int module = 0;
  double theta_c = 0, a21 = 0, a22 = 0, b = 0, k = 0;
  double w[7] = {0, 0, 0, 0, 0, 0, 0};  // reward weights on (1, t, w, t^2, t w, w^2, T^2)
  double centre_theta = 0;
  bool ctrl_valid = false;
  double p01 = 0, p11 = 0;
  double R = 0;     // R_i (ControlCost)
  double q_tt = 0;  // Q_i theta-theta = -2 w_tt: < 0 bottom, > 0 top (SPEC 5.3)
  // The reward model's peak in the section omega = 0, T = 0, as a global
  // angle in (-pi, pi]: theta_c - w_t / (2 w_tt); NaN unless q_tt > 0.
  double peak = std::numeric_limits<double>::quiet_NaN();
  // max Re eig(A - B K) of the controller in use, K = (b / R_i) (P01, P11),
  // A = [[0, 1], [a21, a22]]; NaN without a valid controller.
  double cl_max_re = std::numeric_limits<double>::quiet_NaN();
};

// nullopt unless `values` has the layout's size and its model entries are finite.
std::optional<ModuleModel> ReadModuleModel(int module, std::span<const double> values,
                                           const ControlCost& cost);

// SPEC 8, Figure 5: a bottom module has a21 in [-12, -4], Q_tt < 0 and a
// destabilising controller (max Re eig > 0); a top module has a21 in [4, 12],
// Q_tt > 0, a reward peak within 0.5 rad of pi and max Re eig < 1/(2 tau).
bool IsBottomModule(const ModuleModel& m);
bool IsTopModule(const ModuleModel& m, double tau);
// |wrap(peak - pi)|: how far the top's reward peak is from pi.
double PeakOffPi(const ModuleModel& m);

// The Figure 5 band on one seed's modules (at one snapshot): it holds when a
// bottom and a top module are among them.
struct Figure5Seed {
  int modules = 0, bottom = 0, top = 0;
  bool ok = false;
  // The modules closest to each role (lowest / highest a21), for what fails;
  // indices into the models given, -1 when there are none.
  int lowest = -1, highest = -1;
};
Figure5Seed CheckFigure5(std::span<const ModuleModel> models, double tau);

}  // namespace mmrl::checks
