// The farm worker (worker/farm_worker.h) with no coordinator to reach: a stop
// request ends it promptly (it used to retry Register for ever), and
// give_up_after_ms makes it return the last failure.
#include "worker/farm_worker.h"

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

#include "gtest/gtest.h"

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

}  // namespace
}  // namespace mmrl::worker
