// A cheap check of a JSON text's nesting depth, made before protobuf parses
// it. Protobuf 3.21's JSON parser refuses nesting past 100 levels, but only
// after work that grows about cubically with the depth (arrays nested 20 000
// deep, 40 KB, took 31.8 s to refuse; 30 000 deep 69 s). This scan is one
// linear pass and allocates nothing.
//
// Thread safety: a pure function.
#pragma once

#include <string_view>

#include "absl/status/status.h"

namespace mmrl::runner {

// The deepest nesting of arrays and objects any JSON this project reads may
// have. A sweep file is at most 8 deep (sweep { studies [ study { agents [
// arm { grid [ axis { values [ ... ] } ] } ] } ] }) and a run configuration
// 3; four times the sweep's depth leaves room for what the schema may grow
// and is far below protobuf's own limit of 100. The coordinator's limit on
// what clients send is a flag (mmrl-coordinator --max-json-depth, within
// [kMinJsonDepth, kMaxJsonDepthCap]); files the project reads itself use this.
inline constexpr int kMaxJsonDepth = 32;
inline constexpr int kMinJsonDepth = 8;       // a sweep's own depth
inline constexpr int kMaxJsonDepthCap = 100;  // protobuf's own limit

// OK when no '[' or '{' of `json` is nested deeper than `max_depth`, counting
// only brackets outside JSON strings (a string's escapes, \" included, are
// skipped). Otherwise INVALID_ARGUMENT "nested deeper than N at byte offset
// K", K the offset of the first bracket past the limit. Checks nesting only:
// unbalanced or otherwise malformed text is left for the parser to refuse.
absl::Status CheckJsonDepth(std::string_view json, int max_depth = kMaxJsonDepth);

}  // namespace mmrl::runner
