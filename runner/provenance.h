// The provenance of this process's runs: its build (base/build_info.h), its
// numerics fingerprint, its host and process id (core/run_result.h's
// ProcessProvenance), stamped by ExecuteRun on every result.
//
// The numerics fingerprint is a hash of the trials of a fixed short canonical
// run of every registered (experiment, agent): seed 1, the agent's default
// configuration, FingerprintTrials(experiment) trials. Two binaries with equal
// fingerprints computed the same numbers on these runs (the compiler, its
// flags, Eigen or the code changed nothing visible); different fingerprints
// mean their runs of one (configuration, seed) may differ. It is computed once
// per process, on first use (8 agents: 10-15 ms on an idle core, up to ~30
// ms on a loaded one; `mmrl --version` prints it and its cost).
//
// Thread safety: every function may be called from any thread; the first
// call computes, concurrent first calls wait for it.
#pragma once

#include <memory>
#include <string>

#include "core/run_result.h"

namespace mmrl::runner {

// Trials of each canonical run: hunting 5 (whole trials of up to 100 steps,
// ~0.1-5 ms per agent), pendulum 2 (trials of the task's default 20 s, 2000
// RK4 steps each: ~1-4 ms per agent), to keep the whole under ~50 ms.
constexpr int FingerprintTrials(const std::string& experiment) {
  return experiment == "pendulum" ? 2 : 5;
}

// 16 hex digits: FNV-1a 64 over every canonical run's trial metrics (the bit
// patterns of its doubles), in registry order.
const std::string& NumericsFingerprint();
// Wall time the fingerprint took to compute, s (0 before it was).
double NumericsFingerprintSeconds();

// This process: the build, the fingerprint, the host name and the pid.
std::shared_ptr<const ProcessProvenance> ThisProcess();

// "mmrl-farm 0.1.0 (e1ac5ba01703)" or "... (e1ac5ba01703-dirty.<diff hash>)";
// "a build that sends no provenance" for null.
std::string BuildText(const ProcessProvenance* build);

// The version fence (a sweep is bound to the numerics fingerprint of the
// build that executed its first run): "" when `candidate` has the bound
// fingerprint, else the refusal, naming both builds; `who` says whose build
// `candidate` is ("this worker", "this mmrl").
std::string FenceRefusal(const std::string& sweep, const std::string& bound_fingerprint,
                         const std::string& bound_build, const ProcessProvenance* candidate,
                         const std::string& who);

// What `--version` prints (`binary` names the program), several lines: the
// code version (commit, dirty flag and diff hash), compiler and flags, the
// library versions and the numerics fingerprint with its cost.
std::string VersionText(const std::string& binary);

}  // namespace mmrl::runner
