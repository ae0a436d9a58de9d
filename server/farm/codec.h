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
// Thread safety: stateless functions, and NameTable, which is thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/run.h"
#include "core/run_result.h"
#include "mmrl/v1/farm.pb.h"

namespace mmrl::farm {

// X(member): scalar members of TrialMetrics (besides `trial`), in wire order.
// window_first and the window_* vectors are the run's final-window reduction
// (runner/recording.h), on its last trial only; a trial whose module rows the
// run's recording does not keep has empty responsibility and likelihood.
#define MMRL_TRIAL_SCALAR_FIELDS(X) X(steps) X(reward) X(terminated) X(condition) X(window_first)
// X(member): per-module std::vector<double> members of TrialMetrics.
#define MMRL_TRIAL_MODULE_FIELDS(X) \
  X(responsibility) X(likelihood) X(window_trials) X(window_responsibility) X(window_likelihood)

// X(member): the members of TrialEpoch (core/run_result.h), in wire order
// (RunMetrics.epochs), each carried as a column of doubles.
#define MMRL_TRIAL_EPOCH_FIELDS(X) \
  X(first_trial)                   \
  X(last_trial) X(condition) X(trials) X(steps) X(reward) X(reward_trials) X(terminated)

// The names of the fields above, in wire order.
const std::vector<std::string>& TrialScalarFields();
const std::vector<std::string>& TrialModuleFields();
const std::vector<std::string>& TrialEpochFields();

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
// Writes `epochs` into *out's epochs columns (nothing when empty).
void EncodeEpochs(std::span<const TrialEpoch> epochs, v1::RunMetrics* out);

// Distinct metric names (named scalars, named module scalars and trace
// columns together) one run may use. The most an honest run sends: MLQC(8) of
// the paper with traces, 26 (6 per trial, 8 per module, t/theta/omega/torque
// and lambda_0..7); the largest configuration allowed, MLQC(64) with traces,
// 82. 256 leaves ~10x the paper's.
inline constexpr size_t kMaxNamesPerRun = 256;

// The names decoded from the wire for one run, giving NamedValue and
// trace_columns the stable storage they point into: every decoded
// `const char*` stays valid as long as the table does. The coordinator keeps
// one table per lease and drops it when the lease ends, so one run's names
// never cost another run anything.
//
// Thread safety: Intern may be called from many threads.
class NameTable {
 public:
  explicit NameTable(size_t max_names = kMaxNamesPerRun) : max_names_(max_names) {}
  NameTable(const NameTable&) = delete;
  NameTable& operator=(const NameTable&) = delete;

  // A stable pointer to the table's copy of `name`. INVALID_ARGUMENT for a
  // bad name (not 1..64 of [A-Za-z0-9_.-]), RESOURCE_EXHAUSTED for a new name
  // when the table already holds max_names.
  absl::StatusOr<const char*> Intern(std::string_view name);
  size_t size() const;

 private:
  const size_t max_names_;
  mutable std::mutex mu_;
  std::set<std::string, std::less<>> names_;  // nodes never move: c_str() is stable
};

// Appends the trials of `in` to *out (none when num_trials is 0: a message
// that carries only snapshots, and then no columns), their names interned in
// *names. INVALID_ARGUMENT (and *out unchanged) for wrong column counts or
// lengths, a bad name, a value that does not fit its member (a non-integer
// steps, a terminated that is not 0 or 1), or sizes out of the limits above;
// RESOURCE_EXHAUSTED (and *out unchanged) when *names is full. A refused
// message may leave names in *names (never more than its capacity).
absl::Status DecodeTrials(const v1::RunMetrics& in, NameTable* names,
                          std::vector<TrialMetrics>* out);
absl::Status DecodeSnapshot(const v1::Snapshot& in, ModuleSnapshot* out);
// Appends the epochs of `in` to *out. INVALID_ARGUMENT (and *out unchanged)
// for a wrong column count, columns of unequal lengths or more than
// kMaxTrialsPerMessage rows, epochs in a message without trials, or a value
// that does not fit its member (a non-integer count, trial or condition).
// Whether they are the run's epochs is runner::CheckEpochs's to say.
absl::Status DecodeEpochs(const v1::RunMetrics& in, std::vector<TrialEpoch>* out);

// What buffering decoded metrics costs the coordinator, as it counts it
// against its per-run and per-worker budgets (SchedulerOptions): an estimate
// from sizes, not the allocator's figure. Per trial sizeof(TrialMetrics)
// plus 8 bytes per module value, sizeof(NamedValue) per named (module)
// scalar, sizeof(std::vector<NamedValue>) per module row, 8 bytes per trace
// column and per trace value; per snapshot sizeof(ModuleSnapshot) plus its
// kind's bytes and 8 per value.
// Per epoch, sizeof(TrialEpoch).
int64_t BufferedBytes(std::span<const TrialMetrics> trials,
                      std::span<const ModuleSnapshot> snapshots,
                      std::span<const TrialEpoch> epochs = {});
// The same figure from the wire, before decoding: equal to BufferedBytes of
// what DecodeTrials and DecodeSnapshot make of `in` when they accept it. Cheap
// (it reads sizes, and the counts of one named module column), so that a
// message over budget is refused before it is decoded.
int64_t BufferedBytes(const v1::RunMetrics& in);

// A process's provenance (core/run_result.h) to and from RegisterRequest's
// WorkerBuild. Decode refuses (INVALID_ARGUMENT, naming the field) a string
// longer than kMaxBuildFieldBytes or a negative pid.
inline constexpr size_t kMaxBuildFieldBytes = 1024;
void EncodeBuild(const ProcessProvenance& process, v1::WorkerBuild* out);
absl::StatusOr<std::shared_ptr<const ProcessProvenance>> DecodeBuild(const v1::WorkerBuild& in);

}  // namespace mmrl::farm
