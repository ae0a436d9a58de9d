// Executes one run to completion in the calling thread: builds its Run from
// the registry, runs every trial and takes the snapshots the spec asks for
// (and always one after the last trial). The result's provenance holds this
// process (runner/provenance.h), the run's start, finish and duration, and
// threads = 1 (an executor running several runs at once sets its count).
#pragma once

#include <functional>

#include "absl/status/statusor.h"
#include "core/run_result.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

// `on_trial`, if set, is called after every trial with the number of trials
// done (for progress reports); it must be cheap.
absl::StatusOr<RunResult> ExecuteRun(const v1::RunSpec& spec,
                                     const std::function<void(int)>& on_trial = {});

}  // namespace mmrl::runner
