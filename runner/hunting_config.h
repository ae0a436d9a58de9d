// The hunting task's Options of a configuration message, for the callers
// that read the env of a stored run (the optimum in client/ and dashboard/).
// The conversion itself is runner/options_codec.h, over the parameter table
// of core/hunting/hunting_env.h.
#pragma once

#include "core/hunting/hunting_env.h"
#include "mmrl/v1/config.pb.h"
#include "runner/options_codec.h"

namespace mmrl::runner {

inline hunting::HuntingOptions FromProto(const v1::HuntingConfig& m) {
  return FromProto<hunting::HuntingOptions>(m);
}

}  // namespace mmrl::runner
