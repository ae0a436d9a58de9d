#include "core/pendulum/actor_critic.h"

#include <algorithm>
#include <cmath>

#include "core/pendulum/mlqc.h"
#include "core/util/check.h"
#include "core/util/det_math.h"

namespace mmrl::pendulum {

std::string ActorCriticOptions::Validate() const {
  if (grid_theta < 2 || grid_omega < 2 || grid_theta * grid_omega > 10000) return "bad grid";
  if (window < 1 || (2 * window + 1) * (2 * window + 1) > 64) return "window must be in 1..3";
  if (!(omega_range > 0)) return "omega_range must be positive";
  if (!(tau > 0) || !(kappa > 0) || !(tau_n > 0)) return "time constants must be positive";
  if (!(eta >= 0) || !(eta_actor >= 0) || !(sigma0 >= 0)) return "rates must be non-negative";
  if (!(v1 > v0)) return "v1 must exceed v0";
  return "";
}

ActorCriticAgent::ActorCriticAgent(const ActorCriticOptions& options, const TaskInfo& task,
                                   uint64_t seed)
    : o_(options), dt_(task.dt), t_max_(task.t_max), rng_(seed) {
  MMRL_CHECK(o_.Validate().empty(), o_.Validate());
  const size_t k = static_cast<size_t>(o_.grid_theta) * o_.grid_omega;
  w_.assign(k, 0.0);
  wa_.assign(k, 0.0);
  e_.assign(k, 0.0);
  decay_n_ = DetExp(-dt_ / o_.tau_n);
  gain_n_ = std::sqrt(1 - decay_n_ * decay_n_);
}

void ActorCriticAgent::Features(const PendulumState& x, Basis* out) const {
  const int gt = o_.grid_theta, gw = o_.grid_omega, win = o_.window;
  const double st = 2 * kPi / gt;                   // th spacing, centres at -pi + j st
  const double sw = 2 * o_.omega_range / (gw - 1);  // w spacing, centres at -range + j sw
  const double w = std::clamp(x.omega, -o_.omega_range, o_.omega_range);  // [A]
  const int it = static_cast<int>(std::lround((x.theta + kPi) / st));
  const int iw = static_cast<int>(std::lround((w + o_.omega_range) / sw));
  double at[7], aw[7];
  int jt[7], jw[7], nw = 0;
  for (int d = -win; d <= win; ++d) {
    const int j = it + d;
    const double c = -kPi + j * st;
    const double z = WrapAngle(x.theta - c) / st;
    at[d + win] = DetExp(-z * z);
    jt[d + win] = ((j % gt) + gt) % gt;
  }
  for (int d = -win; d <= win; ++d) {
    const int j = iw + d;
    if (j < 0 || j >= gw) continue;
    const double z = (w - (-o_.omega_range + j * sw)) / sw;
    aw[nw] = DetExp(-z * z);
    jw[nw++] = j;
  }
  out->n = 0;
  double sum = 0;
  for (int a = 0; a < 2 * win + 1; ++a) {
    for (int b = 0; b < nw; ++b) {
      const double v = at[a] * aw[b];
      out->index[out->n] = jt[a] + gt * jw[b];
      out->value[out->n++] = v;
      sum += v;
    }
  }
  for (int k = 0; k < out->n; ++k) out->value[k] /= sum;
}

double ActorCriticAgent::Dot(const std::vector<double>& w, const Basis& b) {
  double s = 0;
  for (int k = 0; k < b.n; ++k) s += w[b.index[k]] * b.value[k];
  return s;
}

double ActorCriticAgent::Value(const PendulumState& x) const {
  Basis b;
  Features(x, &b);
  return Dot(w_, b);
}

double ActorCriticAgent::ActorOutput(const PendulumState& x) const {
  Basis b;
  Features(x, &b);
  return Dot(wa_, b);
}

void ActorCriticAgent::BeginTrial(int /*trial*/) {
  std::fill(e_.begin(), e_.end(), 0.0);
  noise_ = rng_.Normal();  // [A] a stationary draw at every trial start
  sigma_sum_ = 0;
  steps_ = 0;
}

double ActorCriticAgent::Act(const PendulumState& x) {
  Features(x, &cur_);
  const double v = Dot(w_, cur_);
  sigma_ = o_.sigma0 * std::clamp((o_.v1 - v) / (o_.v1 - o_.v0), 0.0, 1.0);
  sigma_sum_ += sigma_;
  ++steps_;
  const double z = Dot(wa_, cur_) + sigma_ * noise_;
  return t_max_ * (2 / kPi) * DetAtan(kPi * z / 2);
}

void ActorCriticAgent::Observe(const PendulumState& /*x*/, double /*torque*/, double /*thdd*/,
                               double reward, const PendulumState& next) {
  // cur_ holds the features of x (from Act).
  const double v = Dot(w_, cur_);
  Basis nb;
  Features(next, &nb);
  const double v_next = Dot(w_, nb);
  const double delta = reward + ((1 - dt_ / o_.tau) * v_next - v) / dt_;
  const double decay = 1 - dt_ / o_.kappa;
  for (double& e : e_) e *= decay;
  for (int k = 0; k < cur_.n; ++k) e_[cur_.index[k]] += dt_ * cur_.value[k];
  const double g = o_.eta * delta * dt_;
  for (size_t k = 0; k < w_.size(); ++k) w_[k] += g * e_[k];
  const double ga = o_.eta_actor * delta * noise_ * dt_;
  for (int k = 0; k < cur_.n; ++k) wa_[cur_.index[k]] += ga * cur_.value[k];
  noise_ = decay_n_ * noise_ + gain_n_ * rng_.Normal();
}

void ActorCriticAgent::EndTrial(double /*upright_time*/) {}

void ActorCriticAgent::TrialScalars(std::vector<NamedValue>* out) const {
  out->push_back({"sigma", steps_ > 0 ? sigma_sum_ / steps_ : 0.0});
}

void ActorCriticAgent::Snapshot(int trial, std::vector<ModuleSnapshot>* out) const {
  out->push_back({trial, 0, "critic", w_});
  out->push_back({trial, 0, "actor", wa_});
}

}  // namespace mmrl::pendulum
