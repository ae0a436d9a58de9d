// The pendulum task's Options of a configuration message, for the callers
// that read the env of a stored or resolved run (the optimum in client/ and
// dashboard/). The conversion itself is runner/options_codec.h, over the
// parameter table of core/pendulum/pendulum_env.h. Read it from a resolved
// RunSpec (runner::Resolve): an agent's preset may set the task's defaults
// (MLQC's b1 uses control_cost 0.05).
#pragma once

#include "core/pendulum/pendulum_env.h"
#include "mmrl/v1/config.pb.h"
#include "runner/options_codec.h"

namespace mmrl::runner {

inline pendulum::PendulumOptions FromProto(const v1::PendulumConfig& m) {
  return FromProto<pendulum::PendulumOptions>(m);
}

}  // namespace mmrl::runner
