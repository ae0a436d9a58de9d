// A run's configuration as named fields: the flat (key, value) form that
// `mmrl export` writes as columns and `mmrl diff` compares, and the list of
// every `--set` key of an (experiment, agent) with its type, default, unit and
// meaning that `mmrl keys` prints.
//
// Keys are the field names of the env and agent messages of
// proto/mmrl/v1/config.proto (what `--set`, sweep files and the store's
// run_config view call them); no registered (experiment, agent) has an env
// and an agent field of one name (tests/runner/config_fields_test.cc), so the
// bare name is unambiguous. Values are text: numbers in the shortest form that
// reads back to the same double, enum values in lower case (as sweep files
// spell them), booleans true/false.
//
// The meaning and unit of a field come from its comment in config.proto,
// compiled into the binary (the descriptor set with source info,
// proto/CMakeLists.txt): "meaning, unit: U (default)". The default printed is
// the resolved default of the (experiment, agent), from the core Options and
// the agent's preset, not the comment's.
//
// Pure functions, thread-safe.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

struct FlatField {
  std::string key;       // "catch_rule"
  std::string scope;     // "env" or "agent"
  std::string value;     // "hunter_first", "0.1", "true", "4"
  bool is_text = false;  // an enum's name (JSON string), else a JSON number or boolean
};

// Every env and agent field of `spec` (resolved first: a configuration stored
// by an older build takes today's defaults for the fields added since), env
// first, each in field-number order. INVALID_ARGUMENT if it does not resolve.
absl::StatusOr<std::vector<FlatField>> FlatConfig(v1::RunSpec spec);

// The shortest text that reads back as `x` (std::to_chars: "20", "0.1", "1e-12").
std::string ShortestDouble(double x);

struct KeyDoc {
  std::string key, scope;
  std::string type;  // "double", "int", "bool", "enum: simultaneous | hunter_first | ..."
  std::string default_value;
  std::string unit;     // "" when the comment gives none
  std::string meaning;  // the config.proto comment without its "unit: U"
};

// Every `--set` key of (experiment, agent), env first. INVALID_ARGUMENT for an
// unknown pair, listing the known ones.
absl::StatusOr<std::vector<KeyDoc>> KeyDocs(const std::string& experiment,
                                            const std::string& agent);

}  // namespace mmrl::runner
