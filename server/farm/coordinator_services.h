// The coordinator's two gRPC services (proto/mmrl/v1/farm.proto), thin
// adapters over its Scheduler and StoreWriter: the client service
// (client_service.cc: submit, status, list, cancel) and the worker service
// (worker_service.cc: register, lease, stream, complete, fail, heartbeat).
// Both validate every input (sizes, ranges, the caller's lease) before
// anything is written. Internal to the coordinator.
//
// Thread safety: gRPC calls the handlers from many threads; they take the
// coordinator's mutex for the scheduler and wait on the writer for the store.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "runner/sweep.h"
#include "server/farm/coordinator.h"
#include "server/store/results_store.h"
#include "server/store/sweep_plan.h"

namespace mmrl::farm {

// Limits on what one call may carry.
inline constexpr size_t kMaxSweepJsonBytes = runner::kMaxSweepFileBytes;  // one limit
inline constexpr int kMaxRunsPerCall = 1024;
inline constexpr int kMaxHeldPerHeartbeat = 4096;
inline constexpr size_t kMaxNameBytes = 128;
inline constexpr size_t kMaxReasonBytes = 4096;

// absl and gRPC status codes have the same numbers.
inline grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

inline grpc::Status Invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

// The scheduler's degraded state for the wire: its start on the wall clock.
inline void ToProto(const DegradedState& d, const Clock& clock, v1::Degraded* out) {
  const int64_t now_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count();
  out->set_cause(d.cause);
  out->set_since_unix_ms(now_unix_ms - (clock.NowMs() - d.since_ms));
}

class Coordinator::ClientService final : public v1::FarmClient::Service {
 public:
  explicit ClientService(Coordinator* c) : c_(c) {}

  grpc::Status SubmitSweep(grpc::ServerContext* ctx, const v1::SubmitSweepRequest* req,
                           v1::SubmitSweepResponse* resp) override;

  grpc::Status GetStatus(grpc::ServerContext* ctx, const v1::GetStatusRequest* req,
                         v1::GetStatusResponse* resp) override;

  grpc::Status ListSweeps(grpc::ServerContext* ctx, const v1::ListSweepsRequest*,
                          v1::ListSweepsResponse* resp) override;

  grpc::Status CancelSweep(grpc::ServerContext* ctx, const v1::CancelSweepRequest* req,
                           v1::CancelSweepResponse* resp) override;

  grpc::Status ResumeSweep(grpc::ServerContext* ctx, const v1::ResumeSweepRequest* req,
                           v1::RequeueResponse* resp) override;

  grpc::Status RetrySweep(grpc::ServerContext* ctx, const v1::RetrySweepRequest* req,
                          v1::RequeueResponse* resp) override;

 private:
  // SubmitSweep's dry run: the plan's difference against the stored sweep.
  grpc::Status DryRun(const store::SweepPlan& plan, v1::SubmitSweepResponse* resp);
  // ResumeSweep, RetrySweep: the store re-queues (ResultsStore::RequeueRuns),
  // then the scheduler queues the same runs.
  grpc::Status Requeue(const std::string& name, store::ResultsStore::Requeue which,
                       bool failed_only, v1::RequeueResponse* resp);

  Coordinator* c_;
};

class Coordinator::WorkerService final : public v1::FarmWorker::Service {
 public:
  explicit WorkerService(Coordinator* c) : c_(c) {}

  grpc::Status Register(grpc::ServerContext* ctx, const v1::RegisterRequest* req,
                        v1::RegisterResponse* resp) override;

  grpc::Status LeaseRuns(grpc::ServerContext* ctx, const v1::LeaseRunsRequest* req,
                         v1::LeaseRunsResponse* resp) override;

  grpc::Status StreamMetrics(grpc::ServerContext* ctx, grpc::ServerReader<v1::MetricsBatch>* reader,
                             v1::StreamMetricsResponse* resp) override;

  grpc::Status CompleteRun(grpc::ServerContext* ctx, const v1::CompleteRunRequest* req,
                           v1::CompleteRunResponse* resp) override;

  grpc::Status FailRun(grpc::ServerContext* ctx, const v1::FailRunRequest* req,
                       v1::FailRunResponse* resp) override;

  grpc::Status Heartbeat(grpc::ServerContext* ctx, const v1::HeartbeatRequest* req,
                         v1::HeartbeatResponse* resp) override;

 private:
  // Token, then a known worker id (NOT_FOUND tells the worker to register again).
  grpc::Status CheckWorker(const grpc::ServerContext& ctx, const std::string& worker_id);

  Coordinator* c_;
};

}  // namespace mmrl::farm
