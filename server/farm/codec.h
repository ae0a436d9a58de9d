// The one place where the core's run metrics (core/run.h TrialMetrics and
// ModuleSnapshot) meet the farm's wire format (proto/mmrl/v1/farm.proto).
//
// Trials travel column by column: one Column of doubles per scalar field and
// one ModuleColumn per per-module field, in the order of the two field lists
// below. Adding a field to TrialMetrics is one edit: add its name to
// MMRL_TRIAL_SCALAR_FIELDS (an int, bool or double member) or
// MMRL_TRIAL_MODULE_FIELDS (a std::vector<double> member). Workers and the
// coordinator exchange the lists at Register, so a version skew is refused
// instead of silently shifting columns.
//
// Ints and bools are carried as doubles, which is exact for |value| < 2^53;
// doubles are carried bit for bit (NaN payloads included).
//
// Thread safety: stateless functions.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run.h"
#include "mmrl/v1/farm.pb.h"

namespace mmrl::farm {

// X(member): scalar members of TrialMetrics (besides `trial`), in wire order.
#define MMRL_TRIAL_SCALAR_FIELDS(X) X(steps) X(reward) X(terminated) X(condition)
// X(member): per-module std::vector<double> members of TrialMetrics.
#define MMRL_TRIAL_MODULE_FIELDS(X) X(responsibility) X(likelihood)

// The names of the fields above, in wire order.
const std::vector<std::string>& TrialScalarFields();
const std::vector<std::string>& TrialModuleFields();

// Limits on one RunMetrics message (validated on decode).
inline constexpr int kMaxTrialsPerMessage = 100000;
inline constexpr int kMaxModules = 1024;
inline constexpr int kMaxSnapshotsPerMessage = 4096;
inline constexpr int kMaxSnapshotValues = 1 << 20;
inline constexpr int kMaxNamedColumns = 64;  // named scalars per trial / per module, trace columns
inline constexpr int kMaxTraceValues = 1 << 20;

// Writes `trials` (consecutive, trial numbers first..) into *out's
// first_trial, num_trials, scalars, modules, named scalars and traces (run_id
// and epoch untouched). The named scalars of every trial (and module) must
// have the names of the first trial's, in the same order (a Run reports them
// in a fixed order); anything else is a bug and aborts.
void EncodeTrials(std::span<const TrialMetrics> trials, v1::RunMetrics* out);
void EncodeSnapshot(const ModuleSnapshot& snapshot, v1::Snapshot* out);

// Names decoded from the wire, with the static storage that NamedValue and
// trace_columns need: interned in a process-wide table (at most 4096 distinct
// names). INVALID_ARGUMENT for a bad name or a full table.
absl::StatusOr<const char*> InternName(const std::string& name);

// Appends the trials of `in` to *out (none when num_trials is 0: a message
// that carries only snapshots, and then no columns). INVALID_ARGUMENT (and *out unchanged)
// for wrong column counts or lengths, a value that does not fit its member
// (a non-integer steps, a terminated that is not 0 or 1), or sizes out of
// the limits above.
absl::Status DecodeTrials(const v1::RunMetrics& in, std::vector<TrialMetrics>* out);
absl::Status DecodeSnapshot(const v1::Snapshot& in, ModuleSnapshot* out);

}  // namespace mmrl::farm
