// The abuse client's raw view of the farm (tests/abuse/abuse_client.cc): the
// generated gRPC stubs of proto/mmrl/v1/farm.proto with the token and a
// deadline on every call, and nothing of the real worker's logic, so that an
// attack can send what no honest worker would.
//
// Leases travel between abuse_client processes in a small text file: the
// `greedy` attack leases runs and keeps them alive by heartbeat, and the
// attacks that need a lease (`poison`, `snapshots`) write under its worker id.
//
// Thread safety: a Farm may be used from many threads (gRPC stubs are);
// Checker is not thread-safe.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "mmrl/v1/farm.grpc.pb.h"

namespace mmrl::abuse {

// Deadlines of the calls, generous so that a loaded 2-core machine does not
// fail the suite: the suite asserts codes and memory, never time.
inline constexpr int kCallSeconds = 60;
inline constexpr int kSubmitSeconds = 180;  // a 20 000-deep JSON took 31.8 s to refuse (issue 10)

struct Farm {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::FarmWorker::Stub> worker;
  std::unique_ptr<v1::FarmClient::Stub> client;
  std::string token;  // empty: none
};

// A plaintext channel to `target` with the token of `token_file` (none if empty).
absl::StatusOr<Farm> Connect(const std::string& target, const std::string& token_file);

// Sets the token metadata and a deadline `seconds` from now on `ctx`.
void Prepare(const Farm& farm, grpc::ClientContext* ctx, int seconds = kCallSeconds);

// "OK", "INVALID_ARGUMENT", ... for logs and comparisons.
std::string CodeName(grpc::StatusCode code);

// Registers a worker with the coordinator's own metric field lists.
grpc::Status Register(const Farm& farm, const std::string& name, int threads,
                      v1::RegisterResponse* out);

// One LeaseRuns(max_runs) call.
grpc::Status Lease(const Farm& farm, const std::string& worker_id, int max_runs,
                   v1::LeaseRunsResponse* out);

// One StreamMetrics call that writes `batches` in order (stopping at the first
// write the server refuses) and returns the call's status; *written counts the
// batches that were written.
grpc::Status Stream(const Farm& farm, const std::vector<const v1::MetricsBatch*>& batches,
                    v1::StreamMetricsResponse* out, int* written = nullptr);

// A lease held by some abuse_client process.
struct HeldLease {
  std::string worker_id;
  int64_t run_id = 0;
  int64_t epoch = 0;
  int trials = 0;       // the run's requested trials
  std::string run_key;  // no spaces
};

absl::Status WriteLeases(const std::string& path, const std::vector<HeldLease>& leases);
absl::StatusOr<std::vector<HeldLease>> ReadLeases(const std::string& path);
// A leased run's spec, beside the lease file (binary protobuf, "PATH.spec.RUN_ID").
absl::Status WriteSpec(const std::string& path, int64_t run_id, const v1::RunSpec& spec);
absl::StatusOr<v1::RunSpec> ReadSpec(const std::string& path, int64_t run_id);

// True when `text` contains `part`, ignoring ASCII case.
bool ContainsNoCase(std::string_view text, std::string_view part);

// Reads the trial count out of a lease's spec.
int TrialsOf(const v1::Lease& lease);

// Collects the expectations of one attack: each prints "ok: ..." or
// "FAIL: ..."; the attack's exit code is 1 if any failed.
class Checker {
 public:
  explicit Checker(std::string attack) : attack_(std::move(attack)) {}
  // Returns `ok`.
  bool Expect(bool ok, const std::string& what);
  // Informational: a measured value, printed as "note: ...".
  void Note(const std::string& what) const;
  int ExitCode() const { return failures_ == 0 ? 0 : 1; }

 private:
  std::string attack_;
  int failures_ = 0;
};

// Milliseconds since `start`.
inline int64_t MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               start)
      .count();
}

}  // namespace mmrl::abuse
