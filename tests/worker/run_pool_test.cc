// The run pool (worker/run_pool.h): every job runs exactly once, StartEach
// hands out the jobs in index order, results do not depend on the thread
// count, and `threads` jobs execute at once, also where that exceeds TBB's
// default worker pool. For the last, the jobs meet: each waits until all have
// started, so the test fails (after the give-up time, not by measuring speed)
// if the pool runs fewer at a time.
#include "worker/run_pool.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/util/rng.h"
#include "gtest/gtest.h"

namespace mmrl::worker {
namespace {

constexpr size_t kJobs = 200;

TEST(RunPoolTest, StartEachRunsEveryJobExactlyOnce) {
  for (int threads : {1, 2, 4}) {
    std::vector<std::atomic<int>> runs(kJobs);
    RunPool pool(threads);
    pool.StartEach(kJobs, [&](size_t i) { runs[i].fetch_add(1); });
    pool.Wait();
    for (size_t i = 0; i < kJobs; ++i) {
      EXPECT_EQ(runs[i].load(), 1) << "job " << i << " with " << threads << " threads";
    }
  }
}

TEST(RunPoolTest, EnqueueRunsEveryJobExactlyOnceAndTheDestructorWaits) {
  for (int threads : {1, 3}) {
    std::vector<std::atomic<int>> runs(kJobs);
    {
      RunPool pool(threads);
      for (size_t i = 0; i < kJobs; ++i) pool.Enqueue([&runs, i] { runs[i].fetch_add(1); });
    }  // ~RunPool waits
    for (size_t i = 0; i < kJobs; ++i) {
      EXPECT_EQ(runs[i].load(), 1) << "job " << i << " with " << threads << " threads";
    }
  }
}

TEST(RunPoolTest, StartEachHandsOutTheJobsInIndexOrder) {
  // One thread: the jobs run one after the other, in index order.
  std::vector<size_t> order;
  RunPool pool(1);
  pool.StartEach(kJobs, [&](size_t i) { order.push_back(i); });
  pool.Wait();
  ASSERT_EQ(order.size(), kJobs);
  for (size_t i = 0; i < kJobs; ++i) EXPECT_EQ(order[i], i);
}

TEST(RunPoolTest, ResultsDoNotDependOnTheThreadCount) {
  // Each job draws from its own stream (as runs do); what a job computes
  // does not depend on which thread ran it or when.
  auto compute = [](int threads) {
    std::vector<uint64_t> out(kJobs);
    RunPool pool(threads);
    pool.StartEach(kJobs, [&](size_t i) {
      Rng rng(DeriveSeed(42, i));
      uint64_t x = 0;
      for (int k = 0; k < 1000; ++k) x ^= rng.NextU64();
      out[i] = x;
    });
    pool.Wait();
    return out;
  };
  const std::vector<uint64_t> one = compute(1);
  EXPECT_EQ(compute(2), one);
  EXPECT_EQ(compute(4), one);
}

TEST(RunPoolTest, WaitWithNoJobsReturns) {
  RunPool pool(2);
  pool.StartEach(0, [](size_t) { FAIL() << "no job to run"; });
  pool.Wait();
  EXPECT_EQ(pool.threads(), 2);
}

// `threads` jobs meet: true when all of them were running at once.
bool AllRanAtOnce(int threads, bool start_each) {
  std::atomic<int> started{0};
  std::mutex mu;
  std::condition_variable cv;
  int finished = 0, met = 0;
  RunPool pool(threads);  // after what its jobs use: destroyed (waiting for them) first
  auto job = [&] {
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
  };
  if (start_each) {
    pool.StartEach(static_cast<size_t>(threads), [&](size_t) { job(); });
  } else {
    for (int i = 0; i < threads; ++i) pool.Enqueue(job);
  }
  std::unique_lock<std::mutex> lock(mu);
  const bool done =
      cv.wait_for(lock, std::chrono::seconds(90), [&] { return finished == threads; });
  EXPECT_TRUE(done) << threads << " threads: only " << finished << " jobs finished";
  const bool all = done && met == threads;
  lock.unlock();  // before ~RunPool waits for the jobs
  return all;
}

TEST(RunPoolTest, RunsAsManyJobsAtOnceAsThreads) {
  for (int threads : {1, 2, 3}) {
    EXPECT_TRUE(AllRanAtOnce(threads, /*start_each=*/false)) << threads << " threads, Enqueue";
    EXPECT_TRUE(AllRanAtOnce(threads, /*start_each=*/true)) << threads << " threads, StartEach";
  }
}

}  // namespace
}  // namespace mmrl::worker
