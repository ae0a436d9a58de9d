#include "runner/hunting_config.h"

namespace mmrl::runner {

// Each field appears once per direction; tests/runner/config_test.cc checks by
// reflection that every proto field survives a round trip, so a field added
// to one side and forgotten on the other fails a test.
#define MMRL_FROM(field) \
  if (m.has_##field()) o.field = m.field()
#define MMRL_TO(field) m->set_##field(o.field)

hunting::HuntingOptions FromProto(const v1::HuntingConfig& m) {
  hunting::HuntingOptions o;
  if (m.has_catch_rule()) o.catch_rule = static_cast<hunting::CatchRule>(m.catch_rule());
  if (m.has_start_rule()) o.start_rule = static_cast<hunting::StartRule>(m.start_rule());
  MMRL_FROM(max_steps);
  MMRL_FROM(catch_reward);
  MMRL_FROM(step_reward);
  return o;
}

void ToProto(const hunting::HuntingOptions& o, v1::HuntingConfig* m) {
  m->set_catch_rule(static_cast<v1::HuntingConfig::CatchRule>(o.catch_rule));
  m->set_start_rule(static_cast<v1::HuntingConfig::StartRule>(o.start_rule));
  MMRL_TO(max_steps);
  MMRL_TO(catch_reward);
  MMRL_TO(step_reward);
}

hunting::FlatQOptions FromProto(const v1::FlatQConfig& m) {
  hunting::FlatQOptions o;
  MMRL_FROM(gamma);
  MMRL_FROM(beta);
  MMRL_FROM(eta);
  return o;
}

void ToProto(const hunting::FlatQOptions& o, v1::FlatQConfig* m) {
  MMRL_TO(gamma);
  MMRL_TO(beta);
  MMRL_TO(eta);
}

hunting::CqlOptions FromProto(const v1::CqlConfig& m) {
  hunting::CqlOptions o;
  MMRL_FROM(modules);
  MMRL_FROM(gamma);
  MMRL_FROM(beta);
  MMRL_FROM(alpha);
  MMRL_FROM(sigma);
  MMRL_FROM(eta);
  MMRL_FROM(init_sd);
  return o;
}

void ToProto(const hunting::CqlOptions& o, v1::CqlConfig* m) {
  MMRL_TO(modules);
  MMRL_TO(gamma);
  MMRL_TO(beta);
  MMRL_TO(alpha);
  MMRL_TO(sigma);
  MMRL_TO(eta);
  MMRL_TO(init_sd);
}

hunting::MmrlOptions FromProto(const v1::MmrlConfig& m) {
  hunting::MmrlOptions o;
  MMRL_FROM(modules);
  MMRL_FROM(gamma);
  MMRL_FROM(beta);
  MMRL_FROM(alpha);
  MMRL_FROM(eta_f);
  MMRL_FROM(eta_r);
  MMRL_FROM(eta_v);
  MMRL_FROM(epsilon);
  MMRL_FROM(init_floor);
  return o;
}

void ToProto(const hunting::MmrlOptions& o, v1::MmrlConfig* m) {
  MMRL_TO(modules);
  MMRL_TO(gamma);
  MMRL_TO(beta);
  MMRL_TO(alpha);
  MMRL_TO(eta_f);
  MMRL_TO(eta_r);
  MMRL_TO(eta_v);
  MMRL_TO(epsilon);
  MMRL_TO(init_floor);
}

#undef MMRL_FROM
#undef MMRL_TO

}  // namespace mmrl::runner
