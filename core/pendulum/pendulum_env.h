// The pendulum swing-up task of Section 5 (SPEC section 4).
//
//   m l^2 thdd = -m g l sin th - mu thd + T,   T clipped to [-Tmax, Tmax]
//   r = -cos th - R T^2 / 2                                             (eq 47)
// th = 0 hangs down; th is reported wrapped into (-pi, pi]. The agent observes
// the state x = (th, w) and its derivative xdot = f(x, T) at the start of the
// step (SPEC 4 [A]: noise-free, eq 2 with nu = 0). One step integrates the
// ODE by classical RK4 over dt with the torque held constant [A].
//
// Non-stationary schedule (SPEC 5.6, Figure 8): trials 1..switch_trial use the
// first parameter set {m, l}; from trial switch_trial + 1 on, the trials
// alternate between the second set {m2, l2} (first) and the first set [A]. A
// switch_trial of 0 disables the schedule (stationary task, Figures 4-7).
//
// `PendulumEnv` owns one run's episode state; it is not thread-safe.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <tuple>

#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::pendulum {

inline constexpr double kPi = 3.14159265358979323846;

// Wraps an angle into (-pi, pi].
inline double WrapAngle(double a) {
  constexpr double kTwoPi = 2 * kPi;
  if (a > -kPi && a <= kPi) return a;
  a = a - kTwoPi * std::floor((a + kPi) / kTwoPi);  // [-pi, pi)
  return a == -kPi ? kPi : a;
}

enum class StartRule {
  kSmallAngle,  // th0 ~ U[-start_range, start_range], w0 = 0 (Figures 4-8) [A]
  kFixed,       // (start_theta, start_omega) every trial (Figure 4b: (0, 0.1))
};

// What the agent observes as thdd (SPEC 4, table "observed xdot" [A]).
enum class ObservedDerivative {
  kTrue = 0,              // f_w(x, T) at the start of the step (eq 2 with nu = 0) [A] default
  kFiniteDifference = 1,  // (w(t + dt) - w(t)) / dt, the mean over the RK4 step [A] option
};

inline constexpr EnumName<StartRule> kStartRuleNames[] = {{StartRule::kSmallAngle, "SMALL_ANGLE"},
                                                          {StartRule::kFixed, "FIXED"}};
inline constexpr EnumName<ObservedDerivative> kObservedDerivativeNames[] = {
    {ObservedDerivative::kTrue, "TRUE_DERIVATIVE"},
    {ObservedDerivative::kFiniteDifference, "FINITE_DIFFERENCE"}};
constexpr std::span<const EnumName<StartRule>> EnumNames(StartRule) { return kStartRuleNames; }
constexpr std::span<const EnumName<ObservedDerivative>> EnumNames(ObservedDerivative) {
  return kObservedDerivativeNames;
}

struct PendulumOptions {
  double m = 1.0;            // mass [P]
  double l = 1.0;            // length [P]
  double g = 9.8;            // gravity [P]
  double mu = 0.1;           // viscous friction [P]
  double t_max = 5.0;        // torque limit Tmax [P] (< m g l)
  double R = 0.1;            // control cost of eq 47 [A] SPEC 4 (R = 0.1)
  double dt = 0.01;          // RK4 step, s [A] SPEC 4
  double trial_time = 20.0;  // s [A] SPEC 4 (Figures 4-7: 20 s; Figure 8: 40 s)
  StartRule start_rule = StartRule::kSmallAngle;
  double start_range = kPi / 4;  // rad, for kSmallAngle [P, Sec. 5]
  double start_theta = 0.0;      // rad, for kFixed
  double start_omega = 0.1;      // rad/s, for kFixed
  // Non-stationary schedule (SPEC 5.6): 0 = off; Figure 8 uses 50.
  int switch_trial = 0;
  double m2 = 0.2;   // second parameter set [P]
  double l2 = 10.0;  // [P]
  ObservedDerivative observed_derivative = ObservedDerivative::kTrue;

  int steps_per_trial() const { return static_cast<int>(trial_time / dt + 0.5); }
  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h); R is "control_cost".
  static constexpr auto Params() {
    using O = PendulumOptions;
    return std::tuple{Param("m", &O::m),
                      Param("l", &O::l),
                      Param("g", &O::g),
                      Param("mu", &O::mu),
                      Param("t_max", &O::t_max),
                      Param("control_cost", &O::R),
                      Param("dt", &O::dt),
                      Param("trial_time", &O::trial_time),
                      Param("start_rule", &O::start_rule),
                      Param("start_range", &O::start_range),
                      Param("start_theta", &O::start_theta),
                      Param("start_omega", &O::start_omega),
                      Param("switch_trial", &O::switch_trial),
                      Param("m2", &O::m2),
                      Param("l2", &O::l2),
                      Param("observed_derivative", &O::observed_derivative)};
  }
};

struct PendulumState {
  double theta = 0;  // wrapped into (-pi, pi]
  double omega = 0;
};

class PendulumEnv {
 public:
  PendulumEnv(const PendulumOptions& options, uint64_t seed);

  // Starts trial `trial` (1-based): picks its parameter set and start state.
  PendulumState Reset(int trial);
  // Angular acceleration f_w(x, T) under the current parameters (T clipped).
  double Acceleration(double theta, double omega, double torque) const;
  // Reward of eq 47 at the current state for torque T (clipped).
  double Reward(double torque) const;
  // Integrates one step with torque T (clipped); returns the new state. If
  // `at_start` is given, it receives f_w(x, T) and r(x, T) at the state the
  // step started from: the same values as Acceleration and Reward, computed
  // from the RK4 step's first stage (one sin/cos evaluation fewer).
  struct StartValues {
    double thdd = 0;
    double reward = 0;
  };
  PendulumState Step(double torque, StartValues* at_start = nullptr);
  // Puts the pendulum at x (theta wrapped) under the current parameters, for
  // planners that integrate from arbitrary states (core/pendulum/optimum.h).
  void SetState(PendulumState x) {
    x_ = {WrapAngle(x.theta), x.omega};
    unwrapped_ = x_.theta;
  }

  double Clip(double torque) const {
    return torque > o_.t_max ? o_.t_max : (torque < -o_.t_max ? -o_.t_max : torque);
  }
  const PendulumState& state() const { return x_; }
  // Unwrapped angle (for counting rotations).
  double unwrapped_theta() const { return unwrapped_; }
  // 0 for the first parameter set, 1 for the second (the trial's condition).
  int condition() const { return condition_; }
  double m() const { return m_; }
  double l() const { return l_; }
  const PendulumOptions& options() const { return o_; }
  // Energy E = m l^2 w^2 / 2 - m g l cos th under the current parameters.
  double Energy() const;

 private:
  PendulumOptions o_;
  Rng rng_;
  double m_, l_;
  double inv_ml2_ = 1, mgl_ = 1, mu_ = 0;
  int condition_ = 0;
  PendulumState x_;
  double unwrapped_ = 0;
};

}  // namespace mmrl::pendulum
