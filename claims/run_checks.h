// The figure checks a claim may name (Statistic.kind CHECK, e.g. "fig5-band"):
// each computes one run's value from what the store holds for it (trials,
// module rows, snapshots), with SPEC 8's rules shared with the report and the
// experiment tests (checks/spec8.h, checks/mlqc_model.h,
// core/hunting/specialisation.h). Which checks exist, and what their values
// mean, is runner/claim_spec.h's table (RunChecks), so that planning refuses
// an unknown name; this file computes exactly those (ComputedChecks, checked
// by tests/claims/run_checks_test.cc).
//
// Thread safety: pure but for the reader (one thread at a time).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/hunting/specialisation.h"
#include "mmrl/v1/config.pb.h"
#include "server/store/results_reader.h"

namespace mmrl::claims {

struct RunTrials;  // claims/evaluate.h

// The value of check `name` on one done run (its stored row, its resolved
// configuration and its trials, as ReadRun reads them); NaN where the run has
// nothing to check (a seed that did not learn, a run without module rows).
// INVALID_ARGUMENT for a name this file does not compute; the reader's errors
// as they come (DATA_LOSS for a malformed snapshot).
absl::StatusOr<double> RunCheckValue(const std::string& name, store::ResultsReader& reader,
                                     const store::DoneRunRow& row, const v1::RunSpec& spec,
                                     const RunTrials& trials);

// Section 4.1's specialisation from a run's stored module_windows rows
// (ResultsReader::ModuleWindows), read from the window first..last only;
// nullopt when the rows hold no such window or no likelihood (a run of an
// older build, or an agent that reports none: read module_trials instead).
std::optional<hunting::Specialisation> SpecialisationFromWindows(
    const std::vector<store::ModuleWindowRow>& rows, int first, int last);

// The names this file computes, sorted.
std::vector<std::string> ComputedChecks();

}  // namespace mmrl::claims
