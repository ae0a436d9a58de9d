// Conversion between the pendulum configuration messages (proto/mmrl/v1/
// config.proto) and the core Options structs, as in hunting_config.h.
// MlqcConfig.preset picks the base Options (b1, b2, b0, paper) before the set
// fields override it; the presets also choose the task's control cost R when
// PendulumConfig.control_cost is unset (b1/b0: 0.05, paper: 0.1; SPEC 5.8).
#pragma once

#include "core/pendulum/actor_critic.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_env.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

pendulum::PendulumOptions FromProto(const v1::PendulumConfig& m);
pendulum::MlqcOptions FromProto(const v1::MlqcConfig& m);
pendulum::ActorCriticOptions FromProto(const v1::ActorCriticConfig& m);

void ToProto(const pendulum::PendulumOptions& o, v1::PendulumConfig* m);
// The preset is written as given (b1 if unset); every other field is set.
void ToProto(const pendulum::MlqcOptions& o, v1::MlqcConfig* m);
void ToProto(const pendulum::ActorCriticOptions& o, v1::ActorCriticConfig* m);

// The control cost R a preset implies when the env leaves it unset.
double PresetControlCost(v1::MlqcConfig::Preset preset);

}  // namespace mmrl::runner
