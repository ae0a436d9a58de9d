// The farm worker's run arena (worker/farm_worker_impl.h): `threads` runs
// execute at once, also where that exceeds TBB's default worker pool. The
// tasks meet: each waits until all have started, so the test fails (after the
// give-up time, not by measuring speed) if the arena runs fewer at a time.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "gtest/gtest.h"
#include "worker/farm_worker_impl.h"

namespace mmrl::worker::internal {
namespace {

TEST(RunArenaTest, RunsAsManyTasksAtOnceAsThreads) {
  for (int threads : {1, 2, 3}) {
    RunArena arena(threads);
    std::atomic<int> started{0};
    std::mutex mu;
    std::condition_variable cv;
    int finished = 0, met = 0;
    for (int i = 0; i < threads; ++i) {
      arena.Enqueue([&] {
        started.fetch_add(1);
        const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
        while (started.load() < threads && std::chrono::steady_clock::now() < give_up) {
          std::this_thread::yield();
        }
        const bool all = started.load() >= threads;
        std::lock_guard<std::mutex> lock(mu);
        met += all ? 1 : 0;
        ++finished;
        cv.notify_all();
      });
    }
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(90), [&] { return finished == threads; }))
        << threads << " threads: only " << finished << " tasks finished";
    EXPECT_EQ(met, threads) << threads << " threads: tasks did not all run at once";
  }
}

}  // namespace
}  // namespace mmrl::worker::internal
