// Scheduler (server/farm/scheduler.h) with a fake clock: leases, expiry,
// retry limit, fencing. No sleeping, no database.
#include "server/farm/scheduler.h"

#include "gtest/gtest.h"

namespace mmrl::farm {
namespace {

class SchedulerTest : public ::testing::Test {
 protected:
  SchedulerTest() : scheduler_(&clock_, {/*lease_ms=*/1000, /*max_attempts=*/3}) {}

  // A sweep "s" of `n` pending runs of `trials` trials, run ids 1..n.
  void AddSweep(int n, int trials = 2) {
    std::vector<store::RunRow> rows;
    std::vector<v1::RunSpec> specs;
    for (int i = 1; i <= n; ++i) {
      store::RunRow row;
      row.run_id = i;
      row.plan.run_key = "k" + std::to_string(i);
      row.plan.trials = trials;
      row.status = "pending";
      rows.push_back(row);
      v1::RunSpec spec;
      spec.set_seed(static_cast<uint64_t>(i));
      specs.push_back(spec);
    }
    scheduler_.AddSweep({7, "s", "{}"}, rows, specs);
  }

  static std::vector<TrialMetrics> Trials(int first, int n) {
    std::vector<TrialMetrics> t(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) t[static_cast<size_t>(i)].trial = first + i;
    return t;
  }

  FakeClock clock_;
  Scheduler scheduler_;
};

TEST_F(SchedulerTest, LeasesInOrderAndBumpsEpoch) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a");
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].run_id, 1);
  EXPECT_EQ(g[1].run_id, 2);
  EXPECT_EQ(g[0].epoch, 1);
  EXPECT_EQ(g[0].spec->seed(), 1u);
  EXPECT_EQ(scheduler_.Lease(w, 5).size(), 1u);
  EXPECT_TRUE(scheduler_.Lease(w, 5).empty());
  EXPECT_EQ(scheduler_.Progress(7)->running, 3);
}

TEST_F(SchedulerTest, ExpiredLeaseIsRequeuedWithNewEpochAndOldOneIsFenced) {
  AddSweep(1);
  const std::string a = scheduler_.RegisterWorker("a");
  const std::string b = scheduler_.RegisterWorker("b");
  const LeaseGrant first = scheduler_.Lease(a, 1).at(0);
  clock_.Advance(999);
  EXPECT_TRUE(scheduler_.ExpireLeases().empty());
  EXPECT_TRUE(scheduler_.CheckLease(a, 1, first.epoch).ok());
  clock_.Advance(1);
  // Expired but not yet collected: already refused.
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.CheckLease(a, 1, first.epoch)));
  const std::vector<Expiry> expired = scheduler_.ExpireLeases();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0].attempts, 1);
  EXPECT_FALSE(expired[0].failed);
  const LeaseGrant second = scheduler_.Lease(b, 1).at(0);
  EXPECT_EQ(second.epoch, first.epoch + 1);
  // The zombie's writes are rejected; the new holder's accepted.
  EXPECT_TRUE(
      absl::IsFailedPrecondition(scheduler_.AppendMetrics(a, 1, first.epoch, Trials(1, 2), {})));
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.BeginCommit(a, 1, first.epoch).status()));
  // Same epoch from another worker: refused too.
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.CheckLease(a, 1, second.epoch)));
  ASSERT_TRUE(scheduler_.AppendMetrics(b, 1, second.epoch, Trials(1, 2), {}).ok());
  absl::StatusOr<RunResult> r = scheduler_.BeginCommit(b, 1, second.epoch);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->trials.size(), 2u);
  scheduler_.FinishCommit(1, true);
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kDone);
  EXPECT_TRUE(scheduler_.Idle());
}

TEST_F(SchedulerTest, RetryLimitFailsRunWithReason) {
  AddSweep(1);
  const std::string w = scheduler_.RegisterWorker("a");
  for (int attempt = 1; attempt <= 3; ++attempt) {
    ASSERT_EQ(scheduler_.Lease(w, 1).size(), 1u) << attempt;
    clock_.Advance(1000);
    const std::vector<Expiry> e = scheduler_.ExpireLeases();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].attempts, attempt);
    EXPECT_EQ(e[0].failed, attempt == 3);
  }
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kFailed);
  EXPECT_TRUE(scheduler_.Lease(w, 1).empty());
  const SweepProgress p = *scheduler_.Progress(7);
  EXPECT_EQ(p.failed, 1);
  ASSERT_EQ(p.failures.size(), 1u);
  EXPECT_NE(p.failures[0].find("lease expired 3 time(s)"), std::string::npos) << p.failures[0];
}

TEST_F(SchedulerTest, HeartbeatRenewsHeldLeasesAndReportsLostOnes) {
  AddSweep(2);
  const std::string w = scheduler_.RegisterWorker("a");
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  clock_.Advance(800);
  // Renew only run 1, and claim a wrong epoch for run 2.
  std::vector<int64_t> lost = scheduler_.Heartbeat(w, {{1, g[0].epoch}, {2, g[1].epoch + 5}});
  EXPECT_EQ(lost, std::vector<int64_t>{2});
  clock_.Advance(800);  // 1600 ms after the grant, 800 after the renewal
  const std::vector<Expiry> e = scheduler_.ExpireLeases();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].run_id, 2);
  EXPECT_TRUE(scheduler_.CheckLease(w, 1, g[0].epoch).ok());
}

TEST_F(SchedulerTest, MetricsMustBeContiguousAndWithinTheRun) {
  AddSweep(1, /*trials=*/4);
  const std::string w = scheduler_.RegisterWorker("a");
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  EXPECT_TRUE(absl::IsInvalidArgument(scheduler_.AppendMetrics(w, 1, g.epoch, Trials(2, 1), {})));
  ASSERT_TRUE(scheduler_.AppendMetrics(w, 1, g.epoch, Trials(1, 2), {}).ok());
  EXPECT_TRUE(absl::IsInvalidArgument(scheduler_.AppendMetrics(w, 1, g.epoch, Trials(3, 3), {})));
  // Incomplete: no commit.
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.BeginCommit(w, 1, g.epoch).status()));
  // A resent stream starts over from trial 1 without duplicating.
  ASSERT_TRUE(scheduler_.AppendMetrics(w, 1, g.epoch, Trials(1, 4), {}).ok());
  absl::StatusOr<RunResult> r = scheduler_.BeginCommit(w, 1, g.epoch);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->trials.size(), 4u);
  EXPECT_EQ(r->trials[3].trial, 4);
  // Committing: cannot expire, cannot be committed twice.
  clock_.Advance(5000);
  EXPECT_TRUE(scheduler_.ExpireLeases().empty());
  EXPECT_FALSE(scheduler_.BeginCommit(w, 1, g.epoch).ok());
  scheduler_.FinishCommit(1, false);  // the transaction failed: back to pending
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kPending);
  EXPECT_EQ(scheduler_.Lease(w, 1).at(0).epoch, g.epoch + 1);
}

TEST_F(SchedulerTest, CancelRevokesLeases) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a");
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  EXPECT_EQ(scheduler_.Cancel(7), 3);
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.CheckLease(w, g.run_id, g.epoch)));
  EXPECT_TRUE(scheduler_.Lease(w, 3).empty());
  EXPECT_EQ(scheduler_.Progress(7)->cancelled, 3);
  EXPECT_TRUE(scheduler_.Idle());
}

TEST_F(SchedulerTest, ReloadKeepsEpochsAndFinishedRuns) {
  std::vector<store::RunRow> rows(3);
  const char* status[] = {"done", "running", "pending"};
  for (int i = 0; i < 3; ++i) {
    rows[i].run_id = i + 1;
    rows[i].plan.run_key = "k" + std::to_string(i);
    rows[i].plan.trials = 5;
    rows[i].status = status[i];
    rows[i].lease_epoch = 4;
  }
  scheduler_.AddSweep({1, "s", "{}"}, rows, std::vector<v1::RunSpec>(3));
  const std::string w = scheduler_.RegisterWorker("a");
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 5);
  ASSERT_EQ(g.size(), 2u);   // the 'running' row is re-queued, the done one is not
  EXPECT_EQ(g[0].epoch, 5);  // persisted epochs keep growing across restarts
  EXPECT_EQ(scheduler_.Progress(1)->trials_done, 5);
}

TEST_F(SchedulerTest, UndoLeaseRequeuesAtTheFront) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a");
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  scheduler_.UndoLease(g);
  std::vector<LeaseGrant> again = scheduler_.Lease(w, 1);
  EXPECT_EQ(again.at(0).run_id, 1);
  EXPECT_GT(again.at(0).epoch, g[0].epoch);
}

}  // namespace
}  // namespace mmrl::farm
