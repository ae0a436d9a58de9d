// What distinguishes a run's configuration from the default of its
// (experiment, agent): the one definition of "default configuration" that the
// report, the run keys of `mmrl run` and any summary share. It reads the
// resolved configuration itself (the runs.config column), never a run key:
// two runs are the same configuration exactly when their resolved env and
// agent messages are equal, whatever their keys say.
//
// Pure functions, thread-safe.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

// (field name, canonical value text as in run keys), e.g. {"catch_rule", "hunter_first"}.
using Params = std::vector<std::pair<std::string, std::string>>;

struct ConfigDiff {
  Params env;    // env fields that differ from the default, in field-number order
  Params agent;  // agent fields that differ from the default, in field-number order
  // Every field of the resolved env message, "name=value;..." in field-number
  // order: two runs face the same environment exactly when their keys are
  // equal (what a comparison between agents must hold fixed).
  std::string env_key;

  bool is_default() const { return env.empty() && agent.empty(); }
  Params all() const;  // env, then agent
};

// The env and agent fields of `spec` whose values differ from those of the
// resolved default spec of spec.experiment() and spec.agent(). `spec` is
// resolved first (a configuration stored by an older build lacks the fields
// added since; they take today's defaults). Seed, trials, snapshot and trace
// trials are not configuration and never differ. INVALID_ARGUMENT when the
// spec does not resolve (unknown agent, a bad value).
absl::StatusOr<ConfigDiff> DifferencesFromDefault(v1::RunSpec spec);

}  // namespace mmrl::runner
