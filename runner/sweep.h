// Sweep files: parsing (protobuf's JSON parser, so errors name the bad field),
// validation and expansion into runs with deterministic identities.
//
// A run's identity is its run key, a canonical text of what distinguishes it
// inside the sweep: "hunting/mmrl/eta_f=0.20000000000000001/seed=3". The key
// is the same whatever the order of axes or overrides in the file, and the
// run's seed is the seed in its key, so `mmrl run` with the same experiment,
// agent, parameters and seed reproduces a sweep run bit for bit.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/config.pb.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/json_depth.h"

namespace mmrl::runner {

// Limits that keep a typo from planning a billion runs.
inline constexpr int kMaxSeedsPerStudy = 100000;
inline constexpr int kMaxTrialsPerRun = 10000000;
// Runs one sweep may expand to: the default of --max-runs-per-sweep
// (mmrl-coordinator, mmrl run-sweep, mmrl local). The paper's largest sweep,
// sweeps/search/mlqc2.json, has 780 runs (all of sweeps/*.json together 601);
// about ten times that. A queued run costs the coordinator ~3.5 KB (an
// accepted 1 M-run sweep peaked at 3.5 GB and took 36 s to reload on restart).
inline constexpr size_t kDefaultMaxRunsPerSweep = 10000;
// The largest value the flag takes.
inline constexpr size_t kMaxRunsPerSweep = 1000000;
// The largest sweep file (its JSON text) that run-sweep, local and submit
// read and the coordinator accepts: 1 MiB.
inline constexpr size_t kMaxSweepFileBytes = 1 << 20;

struct ExpandedRun {
  std::string run_key;
  v1::RunSpec spec;  // resolved: every field set
  int study = 0;     // index of its study in the sweep
};

// A study's seeds (sweep.proto Study.seeds): fixed, or adaptive (SeedRange).
struct StudySeeds {
  bool adaptive = false;
  int min = 0, max = 0, batch = 0;  // fixed: min = max = the number, batch 0
  int planned = 0;                  // the seeds the study expands to now
};
// Reads and checks a study's seeds; INVALID_ARGUMENT names the field under
// `where` ("studies[0].seeds.max: must be >= min (10), got 5").
absl::StatusOr<StudySeeds> ReadStudySeeds(const v1::Study& study, const std::string& where);

// Parses the JSON text of a sweep. INVALID_ARGUMENT names the bad field, or
// says where the text nests deeper than kMaxJsonDepth (runner/json_depth.h;
// checked first, in linear time, before protobuf parses anything).
absl::StatusOr<v1::Sweep> ParseSweepJson(const std::string& json, int max_depth = kMaxJsonDepth);
// The text of a sweep file, unparsed: NOT_FOUND if it cannot be read,
// INVALID_ARGUMENT if it has more than kMaxSweepFileBytes (reads at most one
// byte more). The error names the file.
absl::StatusOr<std::string> ReadSweepText(const std::string& path);
// Reads (as ReadSweepText) and parses a sweep file; the error names the file.
absl::StatusOr<v1::Sweep> ReadSweepFile(const std::string& path);

// A sweep file's value (a `set` or grid entry, an arm's `where`) as the text
// ApplyOverride takes: numbers as %.17g, strings as they are, booleans as
// true/false; INVALID_ARGUMENT for any other kind.
absl::StatusOr<std::string> SweepValueText(const google::protobuf::Value& v);

// The canonical JSON of a sweep (what the store compares on resume).
std::string CanonicalSweepJson(const v1::Sweep& sweep);

// The run key of a resolved spec: "experiment/agent/k=v/.../trials=T/seed=S",
// one k=v for each of `keys` (the parameters set or swept; an "env." or
// "agent." prefix is dropped) in key order, each value as ParameterText
// prints it. The one format of run keys: sweeps and `mmrl run` both use it.
absl::StatusOr<std::string> RunKey(const v1::RunSpec& spec, const std::set<std::string>& keys);

// How many runs `sweep` expands to, counted from its axis sizes and seeds
// without building any (saturating at UINT64_MAX): what ExpandSweep returns
// for a valid sweep (`at_most`: with every adaptive study at its max seeds).
// Cheap: linear in the size of the sweep message.
uint64_t CountSweepRuns(const v1::Sweep& sweep, bool at_most = false);

// Validates a sweep and expands it into resolved runs, in a deterministic
// order. INVALID_ARGUMENT, naming the study and field, for any problem: bad
// name, no studies, an unknown experiment/agent/parameter, a bad value,
// seeds or trials out of range, duplicate runs, or more than `max_runs`
// runs (counted by CountSweepRuns before any run is built; an adaptive
// study counted at its max seeds, so that it can grow); a claim that
// cannot be decided, naming it ("claims[1].arm_a: selects no run of the
// sweep"; runner/claim_spec.h ValidateClaims).
absl::StatusOr<std::vector<ExpandedRun>> ExpandSweep(const v1::Sweep& sweep,
                                                     size_t max_runs = kDefaultMaxRunsPerSweep);

}  // namespace mmrl::runner
