// What the farm's `mmrl` commands share (client/farm_commands*.cc): their
// flags, errors and exit codes, the connection to a coordinator, the progress
// line, and reading a sweep file as the coordinator will. Internal to the CLI.
#pragma once

#include <grpcpp/grpcpp.h>
#include <atomic>

#include <chrono>
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>

#include "absl/status/statusor.h"
#include "base/flags.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "server/farm/auth.h"

namespace mmrl::cli {

// "mmrl COMMAND: MESSAGE" and a hint; returns kExitUsage.
int Usage(std::ostream& err, const std::string& command, const std::string& message);
// "mmrl COMMAND: MESSAGE"; returns kExitFailure.
int Failure(std::ostream& err, const std::string& command, const std::string& message);
// A coordinator's answer: refusals of the request itself are bad usage (2),
// anything else a failure (1).
int RpcError(std::ostream& err, const std::string& command, const grpc::Status& s);

inline const FlagSpec kCoordinatorFlag = {"coordinator", "HOST:PORT", "the coordinator's address"};
inline const FlagSpec kTokenFlag = {"token-file", "FILE", "shared token (else $MMRL_TOKEN_FILE)"};
// `mmrl run-sweep` and `mmrl local`: the limit mmrl-coordinator's flag of the
// same name sets (runner::kDefaultMaxRunsPerSweep, and why, in runner/sweep.h).
inline const FlagSpec kMaxRunsPerSweepFlag = {
    "max-runs-per-sweep", "N", "runs the sweep may expand to, 1..1000000 (default 10000)"};
// The value of --max-runs-per-sweep in `args`, else runner::kDefaultMaxRunsPerSweep.
absl::StatusOr<size_t> MaxRunsPerSweep(const ParsedArgs& args);
inline const FlagSpec kTlsFlag = {"tls-ca", "FILE", "PEM CA bundle: connect with TLS"};

// A connection to a coordinator, from --coordinator, --token-file, --tls-ca.
struct Remote {
  std::unique_ptr<v1::FarmClient::Stub> stub;
  std::string token;

  std::unique_ptr<grpc::ClientContext> Context(int64_t timeout_ms = 30000) const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(timeout_ms));
    farm::AttachToken(ctx.get(), token);
    return ctx;
  }
};

// Token warnings (file mode, plaintext off loopback) go to `err`.
absl::StatusOr<Remote> Connect(const ParsedArgs& args, std::ostream& err);

// True when a sweep has no pending or running run, and its claims do not
// await a decision (which may add a batch of seeds: claims/adaptive.h).
bool Finished(const v1::SweepStatus& s);
// "NAME  10/20 runs done, ...", then a line per claim as last decided.
std::string StatusLine(const v1::SweepStatus& s);

// "degraded since <UTC time> (<n> s): <cause>", for a coordinator whose
// store cannot write.
std::string DegradedLine(const v1::Degraded& d);

// Polls a sweep every poll_ms until it has no pending or running run,
// printing a live progress line (runs done/total, trials/s, ETA, failures) on
// `err` unless `quiet`. When `abandon` is given and becomes true (an embedded
// worker exited), returns ABORTED within one poll. A degraded coordinator
// (its store cannot write) is reported on `err` when it begins and ends;
// once it has been degraded for `degraded_give_up_ms` without a break
// (-1: never), returns UNAVAILABLE with the cause.
grpc::Status WaitFor(const Remote& remote, const std::string& name, std::ostream& err, bool quiet,
                     v1::SweepStatus* last, int poll_ms = 100,
                     const std::atomic<bool>* abandon = nullptr, int64_t degraded_give_up_ms = -1);

// Reads and validates a sweep file exactly as the coordinator will, with a
// limit of `max_runs` runs; *name is the sweep's name.
absl::StatusOr<std::string> LoadSweep(const std::string& path, std::string* name, size_t max_runs);
// Final mean steps (the last fifth of the trials) per run key without its
// seed, mean +- sd over seeds, as `mmrl run-sweep` prints them; read from the
// database read-only.
void PrintFinalSteps(const std::string& db_path, const std::string& sweep, std::ostream& out);

}  // namespace mmrl::cli
