// The farm worker (worker/farm_worker.h) with no coordinator to reach: a stop
// request ends it promptly (it used to retry Register for ever), and
// give_up_after_ms makes it return the last failure. With a coordinator whose
// store cannot write: it waits, and resumes when the store can write again.
#include "worker/farm_worker.h"

#include <grpcpp/grpcpp.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "gtest/gtest.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "server/farm/clock.h"
#include "server/farm/coordinator.h"

namespace mmrl::worker {
namespace {

// Nothing listens on port 1 of the loopback: every call fails with UNAVAILABLE.
std::shared_ptr<grpc::Channel> Unreachable() {
  return grpc::CreateChannel("127.0.0.1:1", grpc::InsecureChannelCredentials());
}

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

TEST(FarmWorkerTest, StopWhileRegisteringReturnsOkPromptly) {
  std::atomic<bool> stop{false};
  FarmWorkerOptions o;
  o.stop = &stop;
  o.stop_grace_ms = 1500;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    stop = true;
  });
  const auto start = std::chrono::steady_clock::now();
  const absl::Status s = RunFarmWorker(Unreachable(), o);
  const double took = SecondsSince(start);
  stopper.join();
  EXPECT_TRUE(s.ok()) << s;
  EXPECT_LT(took, 1.3) << "the stop came after 0.3 s";
}

TEST(FarmWorkerTest, GivesUpWithTheLastFailure) {
  FarmWorkerOptions o;
  o.give_up_after_ms = 200;
  const auto start = std::chrono::steady_clock::now();
  const absl::Status s = RunFarmWorker(Unreachable(), o);
  EXPECT_TRUE(absl::IsUnavailable(s)) << s;
  EXPECT_LT(SecondsSince(start), 5.0);
}

// Polls `done` every 10 ms for up to `seconds`; true once it holds.
template <typename F>
bool Eventually(F done, double seconds = 30) {
  const auto start = std::chrono::steady_clock::now();
  while (!done()) {
    if (SecondsSince(start) > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// A coordinator whose store is full answers; the worker must not take that
// for a dead coordinator: it holds leasing back (it would give up after
// 300 ms of failed calls) and finishes the sweep once space returns.
TEST(FarmWorkerTest, DegradedCoordinatorHoldsTheWorkerBackAndItResumes) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) /
                                    ("mmrl_worker_degraded_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  static const farm::SteadyClock clock;
  farm::CoordinatorOptions co;
  co.db_path = (dir / "farm.db").string();
  co.listen = "";
  co.tick_ms = 5;
  co.scheduler.degraded_probe_ms = 50;
  absl::StatusOr<std::unique_ptr<farm::Coordinator>> c = farm::Coordinator::Open(co, &clock);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE((*c)->Start().ok());
  std::shared_ptr<grpc::Channel> channel = (*c)->InProcessChannel();
  std::unique_ptr<v1::FarmClient::Stub> client = v1::FarmClient::NewStub(channel);
  auto ctx = [] {
    auto x = std::make_unique<grpc::ClientContext>();
    x->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    return x;
  };
  v1::SubmitSweepRequest submit;
  submit.set_sweep_json(R"({"name":"dg","studies":[{"experiment":"hunting",
      "agents":[{"agent":"flat-q"}],"seeds":6,"trials":300}]})");
  v1::SubmitSweepResponse submitted;
  ASSERT_TRUE(client->SubmitSweep(ctx().get(), submit, &submitted).ok());
  ASSERT_TRUE((*c)->SetMaxDbBytes(1).ok());  // full from now on

  std::atomic<bool> stop{false}, exited{false};
  absl::Status status;
  worker::FarmWorkerStats stats;
  std::thread worker([&] {
    FarmWorkerOptions o;
    o.threads = 2;
    o.give_up_after_ms = 300;
    o.stop = &stop;
    status = RunFarmWorker(channel, o, &stats);
    exited = true;
  });
  auto get_status = [&] {
    v1::GetStatusResponse resp;
    EXPECT_TRUE(client->GetStatus(ctx().get(), v1::GetStatusRequest(), &resp).ok());
    return resp;
  };
  EXPECT_TRUE(Eventually([&] { return get_status().has_degraded(); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // > give_up_after_ms
  EXPECT_FALSE(exited.load()) << status;
  EXPECT_EQ(get_status().sweeps(0).runs_done(), 0);
  EXPECT_EQ(get_status().sweeps(0).runs_failed(), 0);

  ASSERT_TRUE((*c)->SetMaxDbBytes(0).ok());  // space returns
  EXPECT_TRUE(Eventually([&] {
    const v1::GetStatusResponse s = get_status();
    return !s.has_degraded() && s.sweeps(0).runs_done() == 6;
  })) << get_status().ShortDebugString();
  EXPECT_FALSE(exited.load()) << status;
  stop = true;
  worker.join();
  EXPECT_TRUE(status.ok()) << status;
  EXPECT_EQ(get_status().sweeps(0).runs_failed(), 0);
  (*c)->Shutdown();
  c->reset();
  std::filesystem::remove_all(dir);
}

// A coordinator that answers LeaseRuns with RESOURCE_EXHAUSTED (as one whose
// store is full did before the degraded answer) until told otherwise.
class RefusingCoordinator final : public v1::FarmWorker::Service {
 public:
  grpc::Status Register(grpc::ServerContext*, const v1::RegisterRequest*,
                        v1::RegisterResponse* resp) override {
    resp->set_worker_id("w1");
    resp->set_lease_ms(10000);
    resp->set_heartbeat_ms(2500);
    return grpc::Status::OK;
  }
  grpc::Status LeaseRuns(grpc::ServerContext*, const v1::LeaseRunsRequest*,
                         v1::LeaseRunsResponse* resp) override {
    ++calls;
    if (refuse) {
      return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "database or disk is full");
    }
    ++answered;
    resp->set_retry_after_ms(20);
    return grpc::Status::OK;
  }
  grpc::Status Heartbeat(grpc::ServerContext*, const v1::HeartbeatRequest*,
                         v1::HeartbeatResponse*) override {
    return grpc::Status::OK;
  }
  std::atomic<bool> refuse{true};
  std::atomic<int> calls{0}, answered{0};
};

// RESOURCE_EXHAUSTED from a coordinator that answers is waited out with
// backoff (at most one LeaseRuns per max_backoff_ms), never a reason to exit,
// even past give_up_after_ms; leasing resumes when it answers again.
TEST(FarmWorkerTest, ResourceExhaustedIsWaitedOutNotFatal) {
  RefusingCoordinator service;
  grpc::ServerBuilder builder;
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  ASSERT_NE(server, nullptr);
  std::atomic<bool> stop{false}, exited{false};
  absl::Status status;
  std::thread worker([&] {
    FarmWorkerOptions o;
    o.max_backoff_ms = 200;
    o.give_up_after_ms = 300;
    o.stop = &stop;
    o.stop_grace_ms = 1000;
    status = RunFarmWorker(server->InProcessChannel(grpc::ChannelArguments()), o);
    exited = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_FALSE(exited.load()) << status;
  // Without the backoff it would ask every 20 ms (~50 times).
  EXPECT_GE(service.calls.load(), 2);
  EXPECT_LE(service.calls.load(), 12);
  service.refuse = false;
  EXPECT_TRUE(Eventually([&] { return service.answered.load() >= 3; }, 10));
  EXPECT_FALSE(exited.load()) << status;
  stop = true;
  worker.join();
  EXPECT_TRUE(status.ok()) << status;
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

}  // namespace
}  // namespace mmrl::worker
