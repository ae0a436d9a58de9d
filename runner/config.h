// Run configuration: the one place where the protobuf schema (proto/) meets the
// core Options structs (core/). Defaults live in core; a RunSpec stores only
// what a user set until it is *resolved*, after which every field is set and
// the JSON form in the results store re-creates the run exactly.
//
// Parameters are addressed by field name ("eta_f", "catch_rule"), optionally
// prefixed with "env." or "agent." to say which message holds them. Values are
// text: numbers, enum names (case-insensitive, "simultaneous"), booleans.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

// Experiment and agent names the registry knows, e.g. {"hunting"}.
const std::vector<std::string>& KnownExperiments();
const std::vector<std::string>& KnownAgents(const std::string& experiment);

// A RunSpec for (experiment, agent) with empty env and agent messages of the
// right type. INVALID_ARGUMENT for an unknown experiment or agent, with the
// list of known ones.
absl::StatusOr<v1::RunSpec> NewRunSpec(const std::string& experiment, const std::string& agent);

// Sets parameter `key` to `value` in the env or agent message of *spec.
// INVALID_ARGUMENT (and *spec unchanged) for an unknown key, a value of the
// wrong type or out of range for the field's type.
absl::Status ApplyOverride(v1::RunSpec* spec, const std::string& key, const std::string& value);

// The canonical text of a parameter's current value in *spec (for run keys).
absl::StatusOr<std::string> ParameterText(const v1::RunSpec& spec, const std::string& key);

// Fills every unset field with the core default and validates the whole
// configuration (the core Options::Validate rules, trials >= 1, snapshot
// trials in range). INVALID_ARGUMENT says which field is wrong.
absl::Status Resolve(v1::RunSpec* spec);

// The resolved spec as compact JSON with proto field names (the runs.config
// column), and back.
std::string ToJson(const v1::RunSpec& spec);
absl::StatusOr<v1::RunSpec> FromJson(const std::string& json);

}  // namespace mmrl::runner
