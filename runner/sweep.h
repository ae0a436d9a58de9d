// Sweep files: parsing (protobuf's JSON parser, so errors name the bad field),
// validation and expansion into runs with deterministic identities.
//
// A run's identity is its run key, a canonical text of what distinguishes it
// inside the sweep: "hunting/mmrl/eta_f=0.20000000000000001/seed=3". The key
// is the same whatever the order of axes or overrides in the file, and the
// run's seed is the seed in its key, so `mmrl run` with the same experiment,
// agent, parameters and seed reproduces a sweep run bit for bit.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"
#include "mmrl/v1/sweep.pb.h"

namespace mmrl::runner {

// Limits that keep a typo from planning a billion runs.
inline constexpr int kMaxSeedsPerStudy = 100000;
inline constexpr int kMaxTrialsPerRun = 10000000;
inline constexpr size_t kMaxRunsPerSweep = 1000000;

struct ExpandedRun {
  std::string run_key;
  v1::RunSpec spec;  // resolved: every field set
};

// Parses the JSON text of a sweep. INVALID_ARGUMENT names the bad field.
absl::StatusOr<v1::Sweep> ParseSweepJson(const std::string& json);
// Reads and parses a sweep file; the error names the file.
absl::StatusOr<v1::Sweep> ReadSweepFile(const std::string& path);

// The canonical JSON of a sweep (what the store compares on resume).
std::string CanonicalSweepJson(const v1::Sweep& sweep);

// Validates a sweep and expands it into resolved runs, in a deterministic
// order. INVALID_ARGUMENT, naming the study and field, for any problem: bad
// name, no studies, an unknown experiment/agent/parameter, a bad value,
// seeds or trials out of range, duplicate runs.
absl::StatusOr<std::vector<ExpandedRun>> ExpandSweep(const v1::Sweep& sweep);

}  // namespace mmrl::runner
