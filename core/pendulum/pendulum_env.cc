#include "core/pendulum/pendulum_env.h"

#include <cmath>

#include "core/pendulum/agent.h"
#include "core/util/fast_math.h"

namespace mmrl::pendulum {

std::string PendulumOptions::Validate() const {
  // Each message names the one field (configuration name) it is about.
  if (!(m > 0)) return "m must be positive";
  if (!(l > 0)) return "l must be positive";
  if (!(m2 > 0)) return "m2 must be positive";
  if (!(l2 > 0)) return "l2 must be positive";
  if (!(g >= 0)) return "g must be non-negative";
  if (!(mu >= 0)) return "mu must be non-negative";
  if (!(t_max > 0)) return "t_max must be positive";
  if (!(R >= 0)) return "control_cost (R of eq 47) must be non-negative";
  if (!(dt > 0) || dt > 0.1) return "dt must be in (0, 0.1]";
  if (!(trial_time >= dt) || trial_time > 1e5) return "trial_time must be in [dt, 1e5]";
  if (!(start_range >= 0) || start_range > kPi) return "start_range must be in [0, pi]";
  if (!std::isfinite(start_theta)) return "start_theta must be finite";
  if (!std::isfinite(start_omega)) return "start_omega must be finite";
  if (switch_trial < 0) return "switch_trial must be >= 0";
  return "";
}

TaskInfo TaskInfoOf(const PendulumOptions& env) {
  const double ml2 = env.m * env.l * env.l;
  TaskInfo t{env.dt, env.t_max, env.R, 1.0 / ml2, env.g / env.l, env.mu / ml2};
  t.num_conditions = env.switch_trial > 0 ? 2 : 1;
  const double ml2_2 = env.m2 * env.l2 * env.l2;
  t.cond_b[0] = t.b;
  t.cond_g_over_l[0] = t.g_over_l;
  t.cond_damping[0] = t.damping;
  t.cond_b[1] = t.num_conditions == 2 ? 1.0 / ml2_2 : t.b;
  t.cond_g_over_l[1] = t.num_conditions == 2 ? env.g / env.l2 : t.g_over_l;
  t.cond_damping[1] = t.num_conditions == 2 ? env.mu / ml2_2 : t.damping;
  return t;
}

PendulumEnv::PendulumEnv(const PendulumOptions& options, uint64_t seed)
    : o_(options), rng_(seed), m_(options.m), l_(options.l) {}

PendulumState PendulumEnv::Reset(int trial) {
  condition_ = 0;
  if (o_.switch_trial > 0 && trial > o_.switch_trial) {
    condition_ = (trial - o_.switch_trial) % 2 == 1 ? 1 : 0;  // trial 51: second set [A]
  }
  m_ = condition_ == 0 ? o_.m : o_.m2;
  l_ = condition_ == 0 ? o_.l : o_.l2;
  inv_ml2_ = 1.0 / (m_ * l_ * l_);
  mgl_ = m_ * o_.g * l_;
  mu_ = o_.mu;
  // The start draw happens every trial whatever the rule, so that the
  // sequence of starts does not depend on the rule of earlier trials.
  const double u = rng_.Uniform();
  if (o_.start_rule == StartRule::kSmallAngle) {
    x_.theta = (2 * u - 1) * o_.start_range;
    x_.omega = 0;
  } else {
    x_.theta = WrapAngle(o_.start_theta);
    x_.omega = o_.start_omega;
  }
  unwrapped_ = x_.theta;
  return x_;
}

// The task's sines and cosines (SPEC 4; eq 47's -cos th) come from
// core/util/fast_math.h: DetSin / DetCos's reduction and polynomials in
// Estrin's form, within 1 ulp of them (relative 2.2e-16), so that an RK4 step,
// whose four stages each wait on a sine, is shorter. RK4 at dt = 0.01 and the
// model are unchanged.
double PendulumEnv::Acceleration(double theta, double omega, double torque) const {
  return (-mgl_ * FastSin(theta) - mu_ * omega + Clip(torque)) * inv_ml2_;
}

double PendulumEnv::Reward(double torque) const {
  const double t = Clip(torque);
  return -FastCos(x_.theta) - 0.5 * o_.R * t * t;
}

double PendulumEnv::Energy() const {
  return 0.5 * m_ * l_ * l_ * x_.omega * x_.omega - mgl_ * FastCos(x_.theta);
}

PendulumState PendulumEnv::Step(double torque, StartValues* at_start) {
  const double t = Clip(torque);
  const double h = o_.dt;
  const double th = x_.theta, w = x_.omega;
  double sin_th, cos_th;
  FastSinCos(th, &sin_th, &cos_th);  // the bits of FastSin and FastCos
  const double k1t = w,
               k1w = (-mgl_ * sin_th - mu_ * w + t) * inv_ml2_;   // == Acceleration(th, w, t)
  if (at_start) *at_start = {k1w, -cos_th - 0.5 * o_.R * t * t};  // == Reward(t), eq 47
  // Acceleration(theta, omega, t) of the stages, inline (t is already clipped).
  const auto accel = [this, t](double theta, double omega) {
    return (-mgl_ * FastSin(theta) - mu_ * omega + t) * inv_ml2_;
  };
  const double k2t = w + 0.5 * h * k1w, k2w = accel(th + 0.5 * h * k1t, k2t);
  const double k3t = w + 0.5 * h * k2w, k3w = accel(th + 0.5 * h * k2t, k3t);
  const double k4t = w + h * k3w, k4w = accel(th + h * k3t, k4t);
  const double dth = h / 6 * (k1t + 2 * k2t + 2 * k3t + k4t);
  unwrapped_ += dth;
  x_.omega = w + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w);
  x_.theta = WrapAngle(th + dth);
  return x_;
}

}  // namespace mmrl::pendulum
