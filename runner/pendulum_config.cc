#include "runner/pendulum_config.h"

namespace mmrl::runner {

// Each field appears once per direction; tests/runner/config_test.cc checks by
// reflection that every proto field survives a round trip.
#define MMRL_FROM(field) \
  if (m.has_##field()) o.field = m.field()
#define MMRL_TO(field) m->set_##field(o.field)

pendulum::PendulumOptions FromProto(const v1::PendulumConfig& m) {
  pendulum::PendulumOptions o;
  MMRL_FROM(m);
  MMRL_FROM(l);
  MMRL_FROM(g);
  MMRL_FROM(mu);
  MMRL_FROM(t_max);
  if (m.has_control_cost()) o.R = m.control_cost();
  MMRL_FROM(dt);
  MMRL_FROM(trial_time);
  if (m.has_start_rule()) o.start_rule = static_cast<pendulum::StartRule>(m.start_rule());
  MMRL_FROM(start_range);
  MMRL_FROM(start_theta);
  MMRL_FROM(start_omega);
  MMRL_FROM(switch_trial);
  MMRL_FROM(m2);
  MMRL_FROM(l2);
  if (m.has_observed_derivative()) {
    o.observed_derivative = static_cast<pendulum::ObservedDerivative>(m.observed_derivative());
  }
  return o;
}

void ToProto(const pendulum::PendulumOptions& o, v1::PendulumConfig* m) {
  MMRL_TO(m);
  MMRL_TO(l);
  MMRL_TO(g);
  MMRL_TO(mu);
  MMRL_TO(t_max);
  m->set_control_cost(o.R);
  MMRL_TO(dt);
  MMRL_TO(trial_time);
  m->set_start_rule(static_cast<v1::PendulumConfig::StartRule>(o.start_rule));
  MMRL_TO(start_range);
  MMRL_TO(start_theta);
  MMRL_TO(start_omega);
  MMRL_TO(switch_trial);
  MMRL_TO(m2);
  MMRL_TO(l2);
  m->set_observed_derivative(
      static_cast<v1::PendulumConfig::ObservedDerivative>(o.observed_derivative));
}

double PresetControlCost(v1::MlqcConfig::Preset preset) {
  return preset == v1::MlqcConfig::PAPER ? 0.1 : 0.05;
}

pendulum::MlqcOptions FromProto(const v1::MlqcConfig& m) {
  pendulum::MlqcOptions o;
  switch (m.preset()) {
    case v1::MlqcConfig::B0:
      o = pendulum::B0Options();
      break;
    case v1::MlqcConfig::PAPER:
      o = pendulum::PaperOptions();
      break;
    case v1::MlqcConfig::B2:
      o = pendulum::B2Options();
      break;
    default:
      o = pendulum::B1Options();
      break;
  }
  MMRL_FROM(modules);
  MMRL_FROM(tau);
  MMRL_FROM(riccati_interval);
  MMRL_FROM(fallback_zero);
  if (m.has_dyn_rule()) o.dyn_rule = static_cast<pendulum::LearningRule>(m.dyn_rule());
  MMRL_FROM(dyn_eta);
  if (m.has_rew_rule()) o.rew_rule = static_cast<pendulum::LearningRule>(m.rew_rule());
  MMRL_FROM(rew_eta);
  MMRL_FROM(forget_time);
  MMRL_FROM(init_cov);
  MMRL_FROM(learn_b);
  MMRL_FROM(learn_r);
  MMRL_FROM(b_floor);
  MMRL_FROM(torque_scale);
  MMRL_FROM(a21_range);
  MMRL_FROM(b_init_random);
  MMRL_FROM(torque_noise);
  if (m.has_error_filter()) o.error_filter = static_cast<pendulum::ErrorFilter>(m.error_filter());
  MMRL_FROM(tau_p);
  MMRL_FROM(sigma0);
  MMRL_FROM(anneal_eta);
  MMRL_FROM(anneal_a);
  MMRL_FROM(tau_c);
  MMRL_FROM(tau_m);
  MMRL_FROM(init_m_theta);
  MMRL_FROM(init_m_omega);
  MMRL_FROM(prior_angle_only);
  MMRL_FROM(m_floor);
  MMRL_FROM(learned_streak);
  MMRL_FROM(success_time);
  MMRL_FROM(learned_rate_scale);
  MMRL_FROM(exact_init);
  return o;
}

void ToProto(const pendulum::MlqcOptions& o, v1::MlqcConfig* m) {
  m->set_preset(m->preset());
  MMRL_TO(modules);
  MMRL_TO(tau);
  MMRL_TO(riccati_interval);
  MMRL_TO(fallback_zero);
  m->set_dyn_rule(static_cast<v1::LearningRule>(o.dyn_rule));
  MMRL_TO(dyn_eta);
  m->set_rew_rule(static_cast<v1::LearningRule>(o.rew_rule));
  MMRL_TO(rew_eta);
  MMRL_TO(forget_time);
  MMRL_TO(init_cov);
  MMRL_TO(learn_b);
  MMRL_TO(learn_r);
  MMRL_TO(b_floor);
  MMRL_TO(torque_scale);
  MMRL_TO(a21_range);
  MMRL_TO(b_init_random);
  MMRL_TO(torque_noise);
  m->set_error_filter(static_cast<v1::MlqcConfig::ErrorFilter>(o.error_filter));
  MMRL_TO(tau_p);
  MMRL_TO(sigma0);
  MMRL_TO(anneal_eta);
  MMRL_TO(anneal_a);
  MMRL_TO(tau_c);
  MMRL_TO(tau_m);
  MMRL_TO(init_m_theta);
  MMRL_TO(init_m_omega);
  MMRL_TO(prior_angle_only);
  MMRL_TO(m_floor);
  MMRL_TO(learned_streak);
  MMRL_TO(success_time);
  MMRL_TO(learned_rate_scale);
  MMRL_TO(exact_init);
}

pendulum::ActorCriticOptions FromProto(const v1::ActorCriticConfig& m) {
  pendulum::ActorCriticOptions o;
  MMRL_FROM(grid_theta);
  MMRL_FROM(grid_omega);
  MMRL_FROM(omega_range);
  MMRL_FROM(window);
  MMRL_FROM(tau);
  MMRL_FROM(kappa);
  MMRL_FROM(eta);
  MMRL_FROM(eta_actor);
  MMRL_FROM(tau_n);
  MMRL_FROM(sigma0);
  MMRL_FROM(v0);
  MMRL_FROM(v1);
  return o;
}

void ToProto(const pendulum::ActorCriticOptions& o, v1::ActorCriticConfig* m) {
  MMRL_TO(grid_theta);
  MMRL_TO(grid_omega);
  MMRL_TO(omega_range);
  MMRL_TO(window);
  MMRL_TO(tau);
  MMRL_TO(kappa);
  MMRL_TO(eta);
  MMRL_TO(eta_actor);
  MMRL_TO(tau_n);
  MMRL_TO(sigma0);
  MMRL_TO(v0);
  MMRL_TO(v1);
}

#undef MMRL_FROM
#undef MMRL_TO

}  // namespace mmrl::runner
