// The registry of runnable (experiment, agent) pairs: how to resolve their
// configuration and how to build their Run. Adding an agent means one
// Register<Experiment, Agent>("name", "config_field") line in registry.cc
// (the agent satisfying core/agent.h, its message in config.proto); the
// CLI, the sweep runner, the workers and the conformance suite then take it
// without knowing what it is.
#pragma once

#include <memory>

#include "absl/status/statusor.h"
#include "core/run.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

// Builds the Run of a resolved spec (see config.h Resolve()).
// INVALID_ARGUMENT for an unknown pair or an unresolved/invalid spec.
absl::StatusOr<std::unique_ptr<Run>> MakeRun(const v1::RunSpec& spec);

}  // namespace mmrl::runner
