// What a run stores of its module rows (config.proto Recording), applied to a
// finished run's result on the thread that computed it (runner::ExecuteRun,
// after the trial loop, so the farm's worker streams only what the run keeps),
// and the reduction every modular run stores whatever its recording: the
// means of its module rows over its final window, per module and condition
// (core/run.h TrialMetrics::window_*, carried by the run's last trial; the
// store's module_windows table). Section 4.1's specialisation and Figure 3's
// labels read that reduction (core/hunting/specialisation.h), so a study that
// keeps no module rows keeps every figure that needs only them.
//
// Thread safety: pure functions.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

// The first trial of a run's final window: its last fifth (at least one
// trial), the window of the report's final performance and the claims' FINAL.
int FinalWindowFirst(int trials);

// OK, or INVALID_ARGUMENT naming the field under `where` ("recording" or
// "studies[0].recording"): an unknown module_trials mode, EVERY with every
// < 1, every set with another mode, a module_metrics name that is not a
// metric name ([A-Za-z0-9_.-], 1 to 64) or given twice. Whether the runs
// report the names is checked against a run (CheckRecordedModuleMetrics).
absl::Status ValidateRecording(const v1::Recording& recording, const std::string& where);
// OK, or INVALID_ARGUMENT naming `where`.module_metrics[i] when a name the
// recording keeps is not one that `trial` (a trial of the run) reports.
absl::Status CheckRecordedModuleMetrics(const v1::Recording& recording, const TrialMetrics& trial,
                                        const std::string& where);
// Whether a run recorded under `recording` stores the module scalar `name`.
bool KeepsModuleMetric(const v1::Recording& recording, std::string_view name);

// Whether a run recorded under `recording` stores the module rows of `trial`.
bool KeepsModuleRows(const v1::Recording& recording, int trial);
// Whether it stores every trial's module rows (mode ALL).
bool KeepsAllModuleRows(const v1::Recording& recording);
// "ALL", "NONE", "EVERY 100": the mode as a sweep file spells it.
std::string RecordingText(const v1::Recording& recording);

// The epoch of the report's hunting learning curves and of trials to
// criterion (SPEC 3: Figure 2 plots 200-trial epochs; claims::kHuntingEpoch,
// dashboard's kHuntingEpoch): a hunting study recorded as epochs must have an
// epoch that divides it (runner/sweep.cc).
inline constexpr int kHuntingCurveEpoch = 200;

// The most epoch rows a run may have: its epochs travel in one message with
// its last trial (server/farm/codec.h kMaxTrialsPerMessage, static_assert'ed
// there), so planning refuses a study whose runs would make more.
inline constexpr int kMaxEpochRowsPerRun = 100000;

// Whether a run recorded under `recording` stores a trials row per trial
// (trials ALL) rather than its epochs' sums (EPOCHS).
bool KeepsTrialRows(const v1::Recording& recording);
// Trials per epoch: `epoch` under EPOCHS, else 1 (every trial its own).
int EpochTrials(const v1::Recording& recording);
// Whether trials first..last of a run of `trials` trials are whole epochs of
// `recording` (always under ALL): a mean over them is exact from the epochs.
bool OnEpochBoundaries(const v1::Recording& recording, int first, int last, int trials);
// The epochs of `trials` (numbered 1..n in order), `epoch` trials each (the
// last one shorter when `epoch` does not divide n), per condition that occurs
// in an epoch, in (last_trial, condition) order; sums in trial order.
std::vector<TrialEpoch> ReduceToEpochs(std::span<const TrialMetrics> trials, int epoch);

// Reduces the module rows of `result` over its final window onto its last
// trial (a modular run only: window_first, window_trials,
// window_responsibility, window_likelihood; `num_conditions` is the run's
// TrialShape::num_conditions), then drops the module rows `recording` does
// not keep, and the module scalars whose names it does not keep. The trials'
// other fields are untouched. Under trials EPOCHS: result->epochs holds the
// epochs (ReduceToEpochs) and result->trials the last trial alone, the
// carrier of the window, with no module rows, scalars or trace.
void ApplyRecording(const v1::Recording& recording, int num_conditions, RunResult* result);

}  // namespace mmrl::runner
