// Scheduler (server/farm/scheduler.h) with a fake clock: leases, expiry,
// retry limit, fencing. No sleeping, no database.
#include "server/farm/scheduler.h"

#include <sqlite3.h>

#include <memory>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "runner/config.h"
#include "server/store/sqlite.h"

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
      row.plan.run_key = absl::StrCat("k", i);  // (GCC 12 -Wrestrict misfires on "k" + to_string)
      row.plan.trials = trials;
      row.status = "pending";
      rows.push_back(row);
      specs.push_back(Spec("hunting", "flat-q", trials, static_cast<uint64_t>(i)));
    }
    scheduler_.AddSweep({7, "s", "{}"}, rows, specs);
  }

  // Streams all `trials` trials of a granted lease and commits them.
  void Finish(const std::string& w, const LeaseGrant& g, int trials = 2) {
    ASSERT_TRUE(scheduler_.AppendMetrics(w, g.run_id, g.epoch, Trials(1, trials), {}).ok());
    ASSERT_TRUE(scheduler_.BeginCommit(w, g.run_id, g.epoch).ok());
    scheduler_.FinishCommit(g.run_id, absl::OkStatus());
  }

  // A resolved spec of (experiment, agent).
  static v1::RunSpec Spec(const std::string& experiment, const std::string& agent, int trials,
                          uint64_t seed = 1) {
    absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec(experiment, agent);
    EXPECT_TRUE(spec.ok()) << spec.status();
    spec->set_trials(trials);
    spec->set_seed(seed);
    const absl::Status s = runner::Resolve(&*spec);
    EXPECT_TRUE(s.ok()) << s;
    return *spec;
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
  const std::string w = scheduler_.RegisterWorker("a", 2);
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
  const std::string a = scheduler_.RegisterWorker("a", 1);
  const std::string b = scheduler_.RegisterWorker("b", 1);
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
  scheduler_.FinishCommit(1, absl::OkStatus());
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kDone);
  EXPECT_TRUE(scheduler_.Idle());
}

TEST_F(SchedulerTest, RetryLimitFailsRunWithReason) {
  AddSweep(1);
  const std::string w = scheduler_.RegisterWorker("a", 1);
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

// Requeue (mmrl retry / resume): a failed run gets a new round, its full
// budget of attempts again, with the spec it is given; a run in any other
// phase is left alone; the epoch keeps growing.
TEST_F(SchedulerTest, RequeueGivesAFailedRunANewRoundAndLeavesOtherPhasesAlone) {
  AddSweep(2);
  const std::string w = scheduler_.RegisterWorker("a", 1);
  for (int attempt = 1; attempt <= 3; ++attempt) {
    std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
    ASSERT_EQ(g.size(), 1u);
    if (g[0].run_id == 2) {  // run 2 finishes; run 1 expires three times
      Finish(w, g[0]);
      g = scheduler_.Lease(w, 1);
      ASSERT_EQ(g.size(), 1u);
    }
    clock_.Advance(1000);
    ASSERT_EQ(scheduler_.ExpireLeases().size(), 1u);
  }
  ASSERT_EQ(scheduler_.PhaseOf(1), RunPhase::kFailed);
  ASSERT_EQ(scheduler_.PhaseOf(2), RunPhase::kDone);
  store::RunRow one, two;
  one.run_id = 1;
  two.run_id = 2;
  EXPECT_EQ(scheduler_.Requeue({one, two}, {Spec("hunting", "flat-q", 2, 41), v1::RunSpec()}), 1);
  EXPECT_EQ(scheduler_.PhaseOf(2), RunPhase::kDone);
  EXPECT_EQ(scheduler_.Progress(7)->failed, 0);
  EXPECT_TRUE(scheduler_.Progress(7)->failures.empty());
  // A new round: three more expiries before it fails again.
  for (int attempt = 1; attempt <= 3; ++attempt) {
    const std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
    ASSERT_EQ(g.size(), 1u) << attempt;
    EXPECT_EQ(g[0].run_id, 1);
    EXPECT_EQ(g[0].epoch, 3 + attempt);
    EXPECT_EQ(g[0].spec->seed(), 41u);
    clock_.Advance(1000);
    const std::vector<Expiry> e = scheduler_.ExpireLeases();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].attempts, attempt);
    EXPECT_EQ(e[0].failed, attempt == 3);
  }
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kFailed);
  store::RunRow unknown;
  unknown.run_id = 99;
  EXPECT_EQ(scheduler_.Requeue({unknown}, {v1::RunSpec()}), 0);
}

TEST_F(SchedulerTest, HeartbeatRenewsHeldLeasesAndReportsLostOnes) {
  AddSweep(2);
  const std::string w = scheduler_.RegisterWorker("a", 1);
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
  const std::string w = scheduler_.RegisterWorker("a", 1);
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
  scheduler_.FinishCommit(
      1, absl::UnavailableError(
             "store writer stopped"));  // not attempted: back to pending, no attempt counted
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kPending);
  EXPECT_EQ(scheduler_.Lease(w, 1).at(0).epoch, g.epoch + 1);
}

TEST_F(SchedulerTest, CancelRevokesLeases) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  EXPECT_EQ(scheduler_.Cancel(7), 3);
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.CheckLease(w, g.run_id, g.epoch)));
  EXPECT_TRUE(scheduler_.Lease(w, 3).empty());
  EXPECT_EQ(scheduler_.Progress(7)->cancelled, 3);
  EXPECT_TRUE(scheduler_.Idle());
  // Resumed: queued again, each once (the stale queue entries are skipped).
  std::vector<store::RunRow> rows(3);
  std::vector<v1::RunSpec> specs;
  for (int i = 0; i < 3; ++i) {
    rows[static_cast<size_t>(i)].run_id = i + 1;
    specs.push_back(Spec("hunting", "flat-q", 2, static_cast<uint64_t>(i + 1)));
  }
  EXPECT_EQ(scheduler_.Requeue(rows, specs), 3);
  EXPECT_FALSE(scheduler_.Idle());
  const std::string v = scheduler_.RegisterWorker("b", 4);
  const std::vector<LeaseGrant> again = scheduler_.Lease(v, 8);
  ASSERT_EQ(again.size(), 3u);
  EXPECT_GT(again[0].epoch, 0);
  EXPECT_EQ(scheduler_.Progress(7)->cancelled, 0);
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
  const std::string w = scheduler_.RegisterWorker("a", 1);
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 5);
  ASSERT_EQ(g.size(), 2u);   // the 'running' row is re-queued, the done one is not
  EXPECT_EQ(g[0].epoch, 5);  // persisted epochs keep growing across restarts
  EXPECT_EQ(scheduler_.Progress(1)->trials_done, 5);
}

TEST_F(SchedulerTest, UndoLeaseRequeuesAtTheFront) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a", 1);
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  scheduler_.UndoLease(g);
  std::vector<LeaseGrant> again = scheduler_.Lease(w, 1);
  EXPECT_EQ(again.at(0).run_id, 1);
  EXPECT_GT(again.at(0).epoch, g[0].epoch);
}

TEST_F(SchedulerTest, GreedyWorkerGetsTwoLeasesPerThreadAndTheOtherStillGetsRuns) {
  AddSweep(1000);
  const std::string greedy = scheduler_.RegisterWorker("greedy", 1);
  EXPECT_EQ(scheduler_.LeaseCap(greedy), 2);
  const std::vector<LeaseGrant> held = scheduler_.Lease(greedy, 1024);
  ASSERT_EQ(held.size(), 2u);
  EXPECT_TRUE(scheduler_.Lease(greedy, 1024).empty());  // full: nothing more
  // It keeps what it holds alive, and still gets nothing more.
  for (int beat = 0; beat < 5; ++beat) {
    clock_.Advance(500);
    EXPECT_TRUE(
        scheduler_
            .Heartbeat(greedy, {{held[0].run_id, held[0].epoch}, {held[1].run_id, held[1].epoch}})
            .empty());
    EXPECT_TRUE(scheduler_.ExpireLeases().empty());
    EXPECT_TRUE(scheduler_.Lease(greedy, 1024).empty());
  }
  const std::string other = scheduler_.RegisterWorker("other", 4);
  const std::vector<LeaseGrant> others = scheduler_.Lease(other, 1024);
  EXPECT_EQ(others.size(), 8u);
  EXPECT_EQ(scheduler_.Progress(7)->pending, 1000 - 2 - 8);
  // A finished lease makes room for exactly one more.
  Finish(greedy, held[0]);
  EXPECT_EQ(scheduler_.LeasesHeld(greedy), 1);
  EXPECT_EQ(scheduler_.Lease(greedy, 1024).size(), 1u);
  EXPECT_TRUE(scheduler_.Lease(greedy, 1024).empty());
}

TEST_F(SchedulerTest, HardCapBindsWhateverThreadsAWorkerClaims) {
  SchedulerOptions o;
  o.lease_ms = 1000;
  o.max_leases_per_worker = 5;
  Scheduler scheduler(&clock_, o);
  std::vector<store::RunRow> rows(20);
  for (int i = 0; i < 20; ++i) {
    rows[i].run_id = i + 1;
    rows[i].plan.trials = 1;
    rows[i].status = "pending";
  }
  scheduler.AddSweep({1, "s", "{}"}, rows, std::vector<v1::RunSpec>(20));
  const std::string liar = scheduler.RegisterWorker("liar", 256);
  EXPECT_EQ(scheduler.LeaseCap(liar), 5);
  EXPECT_EQ(scheduler.Lease(liar, 1024).size(), 5u);
  EXPECT_TRUE(scheduler.Lease(liar, 1).empty());
  EXPECT_EQ(scheduler.LeaseCap(scheduler.RegisterWorker("zero", 0)), 2);  // max(threads, 1) * 2
  EXPECT_EQ(scheduler.LeaseCap("nobody"), 0);
  EXPECT_TRUE(scheduler.Lease("nobody", 1).empty());
}

TEST_F(SchedulerTest, EveryWayALeaseEndsGivesItsPlaceBack) {
  AddSweep(10, /*trials=*/2);
  const std::string w = scheduler_.RegisterWorker("a", 1);  // cap 2
  auto lease_one = [&] {
    std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
    EXPECT_EQ(g.size(), 1u);
    return g.empty() ? LeaseGrant{} : g[0];
  };
  // Undone (its persistence failed).
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  ASSERT_EQ(g.size(), 2u);
  scheduler_.UndoLease({g[1]});
  EXPECT_EQ(scheduler_.LeasesHeld(w), 1);
  LeaseGrant b = lease_one();
  // Committing still counts; a failed commit gives the place back.
  ASSERT_TRUE(scheduler_.AppendMetrics(w, b.run_id, b.epoch, Trials(1, 2), {}).ok());
  ASSERT_TRUE(scheduler_.BeginCommit(w, b.run_id, b.epoch).ok());
  EXPECT_TRUE(scheduler_.Lease(w, 1).empty());
  scheduler_.FinishCommit(b.run_id, absl::UnavailableError("store writer stopped"));
  EXPECT_EQ(scheduler_.LeasesHeld(w), 1);
  b = lease_one();
  // Failed by the worker.
  ASSERT_TRUE(scheduler_.BeginFail(w, b.run_id, b.epoch).ok());
  EXPECT_TRUE(scheduler_.Lease(w, 1).empty());
  scheduler_.FinishFail(b.run_id, absl::OkStatus(), "boom");
  b = lease_one();
  // Expired.
  clock_.Advance(1000);
  EXPECT_EQ(scheduler_.ExpireLeases().size(), 2u);
  EXPECT_EQ(scheduler_.LeasesHeld(w), 0);
  ASSERT_EQ(scheduler_.Lease(w, 1024).size(), 2u);
  // Cancelled.
  EXPECT_GT(scheduler_.Cancel(7), 0);
  EXPECT_EQ(scheduler_.LeasesHeld(w), 0);
}

TEST_F(SchedulerTest, NameTablesBelongToTheCurrentLeaseAndDieWithIt) {
  AddSweep(1);
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const std::string other = scheduler_.RegisterWorker("b", 1);
  // Nothing for a run that is not the caller's current lease.
  EXPECT_TRUE(absl::IsNotFound(scheduler_.LeaseNames(w, 999999, 1).status()));
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.LeaseNames(w, 1, 1).status()));
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.LeaseNames(other, 1, g.epoch).status()));
  EXPECT_TRUE(absl::IsFailedPrecondition(scheduler_.LeaseNames(w, 1, g.epoch + 1).status()));
  absl::StatusOr<std::shared_ptr<NameTable>> names = scheduler_.LeaseNames(w, 1, g.epoch);
  ASSERT_TRUE(names.ok()) << names.status();
  EXPECT_EQ(*scheduler_.LeaseNames(w, 1, g.epoch), *names);  // one table per lease
  ASSERT_TRUE((*names)->Intern("upright_time").ok());
  const std::weak_ptr<NameTable> first = *names;
  names = absl::UnknownError("released");
  // The lease expires: its table goes with it, and the next lease starts empty.
  clock_.Advance(1000);
  ASSERT_EQ(scheduler_.ExpireLeases().size(), 1u);
  EXPECT_TRUE(first.expired());
  const LeaseGrant again = scheduler_.Lease(w, 1).at(0);
  ASSERT_EQ(again.run_id, 1);
  EXPECT_EQ((*scheduler_.LeaseNames(w, 1, again.epoch))->size(), 0u);
  // A commit hands the table to the committer, then drops the scheduler's.
  std::vector<TrialMetrics> trials = Trials(1, 2);
  const char* name = *(*scheduler_.LeaseNames(w, 1, again.epoch))->Intern("sigma");
  for (TrialMetrics& t : trials) t.scalars.push_back({name, 1.0});
  ASSERT_TRUE(scheduler_.AppendMetrics(w, 1, again.epoch, std::move(trials), {}).ok());
  std::shared_ptr<const NameTable> held;
  absl::StatusOr<RunResult> r = scheduler_.BeginCommit(w, 1, again.epoch, &held);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_NE(held, nullptr);
  scheduler_.FinishCommit(1, absl::OkStatus());
  EXPECT_EQ(held.use_count(), 1);
  EXPECT_STREQ(r->trials[0].scalars[0].name, "sigma");
}

// Statuses as the store makes them (server/store/sqlite.h): the SQLite result
// code travels with the status.
absl::Status DuplicateKey() {
  return store::SqliteError(nullptr, SQLITE_CONSTRAINT_PRIMARYKEY, "insert snapshot");
}
absl::Status DiskFull() { return store::SqliteError(nullptr, SQLITE_FULL, "commit"); }

// One failed commit of the run's own data is an attempt, as an expiry is;
// at max_attempts the run fails for good with the cause, and a bad run goes
// to the back of the queue rather than the head.
TEST_F(SchedulerTest, CommitFailureOfTheRunsDataCountsAttemptsAndFailsAtMax) {
  AddSweep(2);
  const std::string w = scheduler_.RegisterWorker("host:1", 1);
  auto fail_commit = [&](int64_t run_id) {
    std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
    EXPECT_EQ(g.size(), 1u);
    if (g.empty()) return CommitVerdict{};
    EXPECT_EQ(g[0].run_id, run_id);
    EXPECT_TRUE(scheduler_.AppendMetrics(w, g[0].run_id, g[0].epoch, Trials(1, 2), {}).ok());
    EXPECT_TRUE(scheduler_.BeginCommit(w, g[0].run_id, g[0].epoch).ok());
    return scheduler_.FinishCommit(g[0].run_id, DuplicateKey());
  };
  CommitVerdict v = fail_commit(1);
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kRetry);
  EXPECT_EQ(v.attempts, 1);
  EXPECT_EQ(v.run_key, "k1");
  EXPECT_NE(v.worker.find("host:1"), std::string::npos) << v.worker;
  EXPECT_NE(v.cause.find("insert snapshot"), std::string::npos) << v.cause;
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kPending);
  EXPECT_FALSE(scheduler_.degraded());
  EXPECT_EQ(scheduler_.LeasesHeld(w), 0);
  Finish(w, scheduler_.Lease(w, 1).at(0));  // run 2 came first: 1 went to the back
  EXPECT_EQ(scheduler_.PhaseOf(2), RunPhase::kDone);
  // An expiry and a failed commit count alike.
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
  ASSERT_EQ(g.size(), 1u);
  clock_.Advance(1000);
  ASSERT_EQ(scheduler_.ExpireLeases().size(), 1u);
  v = fail_commit(1);
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kFailed);
  EXPECT_EQ(v.attempts, 3);
  EXPECT_EQ(scheduler_.PhaseOf(1), RunPhase::kFailed);
  EXPECT_NE(v.error.find("commit failed"), std::string::npos) << v.error;
  EXPECT_NE(v.error.find("insert snapshot"), std::string::npos) << v.error;
  EXPECT_TRUE(scheduler_.Lease(w, 1).empty());
  const SweepProgress p = *scheduler_.Progress(7);
  EXPECT_EQ(p.failed, 1);
  ASSERT_EQ(p.failures.size(), 1u);
  EXPECT_EQ(p.failures[0], "k1: " + v.error);
}

// A store that cannot write blames no run: the scheduler is degraded, leases
// nothing, keeps the result for the probe, and leaves the state on the first
// commit that succeeds.
TEST_F(SchedulerTest, StoreThatCannotWriteDegradesWithholdsLeasesAndRecovers) {
  AddSweep(3);
  const std::string w = scheduler_.RegisterWorker("a", 2);
  const std::string other = scheduler_.RegisterWorker("b", 1);
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
  ASSERT_EQ(g.size(), 1u);
  ASSERT_TRUE(scheduler_.AppendMetrics(w, g[0].run_id, g[0].epoch, Trials(1, 2), {}).ok());
  absl::StatusOr<RunResult> r = scheduler_.BeginCommit(w, g[0].run_id, g[0].epoch);
  ASSERT_TRUE(r.ok());
  auto result = std::make_shared<const RunResult>(std::move(*r));
  CommitVerdict v = scheduler_.FinishCommit(g[0].run_id, DiskFull(), result);
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kParked);
  EXPECT_TRUE(v.entered_degraded);
  EXPECT_EQ(v.attempts, 0);
  ASSERT_TRUE(scheduler_.degraded());
  EXPECT_NE(scheduler_.degraded()->cause.find("full"), std::string::npos);
  EXPECT_EQ(scheduler_.degraded()->since_ms, clock_.NowMs());
  EXPECT_EQ(scheduler_.PhaseOf(g[0].run_id), RunPhase::kCommitting);  // parked: cannot expire
  EXPECT_EQ(scheduler_.LeasesHeld(w), 0);
  EXPECT_EQ(scheduler_.parked(), 1u);
  // No leases while degraded, for anyone, though two runs are pending.
  EXPECT_TRUE(scheduler_.Lease(w, 2).empty());
  EXPECT_TRUE(scheduler_.Lease(other, 1).empty());
  EXPECT_EQ(scheduler_.Progress(7)->pending, 2);
  clock_.Advance(5000);
  EXPECT_TRUE(scheduler_.ExpireLeases().empty());
  EXPECT_EQ(scheduler_.Progress(7)->failed, 0);
  // The probe, once per degraded_probe_ms: the parked commit to retry.
  std::optional<std::vector<ParkedCommit>> probe = scheduler_.TakeProbe();
  ASSERT_TRUE(probe.has_value());
  ASSERT_EQ(probe->size(), 1u);
  EXPECT_EQ((*probe)[0].result, result);
  EXPECT_FALSE(scheduler_.TakeProbe().has_value());  // not due again yet
  // Still full: parked again, still degraded since the first failure.
  v = scheduler_.FinishCommit(g[0].run_id, DiskFull(), (*probe)[0].result);
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kParked);
  EXPECT_FALSE(v.entered_degraded);
  EXPECT_EQ(scheduler_.degraded()->since_ms, clock_.NowMs() - 5000);
  clock_.Advance(scheduler_.options().degraded_probe_ms);
  probe = scheduler_.TakeProbe();
  ASSERT_TRUE(probe.has_value() && probe->size() == 1u);
  // Space returns: the retried commit succeeds and leasing resumes.
  v = scheduler_.FinishCommit(g[0].run_id, absl::OkStatus());
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kDone);
  EXPECT_TRUE(v.left_degraded);
  EXPECT_EQ(v.degraded_ms, 5000 + scheduler_.options().degraded_probe_ms);
  EXPECT_FALSE(scheduler_.degraded());
  EXPECT_EQ(scheduler_.PhaseOf(g[0].run_id), RunPhase::kDone);
  EXPECT_EQ(scheduler_.Lease(other, 1).size(), 1u);
  EXPECT_FALSE(scheduler_.TakeProbe().has_value());
}

// Without a result to keep (a failed FailRun record), the run is pending
// again and the probe is a small write; the degraded state ends when it
// succeeds (LeaveDegraded).
TEST_F(SchedulerTest, DegradedWithNothingParkedProbesWithASmallWrite) {
  AddSweep(2);
  const std::string w = scheduler_.RegisterWorker("a", 1);
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 1);
  ASSERT_EQ(g.size(), 1u);
  ASSERT_TRUE(scheduler_.BeginFail(w, g[0].run_id, g[0].epoch).ok());
  const CommitVerdict v = scheduler_.FinishFail(
      g[0].run_id, store::SqliteError(nullptr, SQLITE_IOERR_WRITE, "w"), "worker: boom");
  EXPECT_EQ(v.kind, CommitVerdict::Kind::kRequeued);
  EXPECT_TRUE(v.entered_degraded);
  EXPECT_EQ(scheduler_.PhaseOf(g[0].run_id), RunPhase::kPending);
  EXPECT_TRUE(scheduler_.Lease(w, 1).empty());
  EXPECT_FALSE(scheduler_.TakeProbe().has_value());
  clock_.Advance(scheduler_.options().degraded_probe_ms);
  std::optional<std::vector<ParkedCommit>> probe = scheduler_.TakeProbe();
  ASSERT_TRUE(probe.has_value());
  EXPECT_TRUE(probe->empty());
  EXPECT_EQ(scheduler_.LeaveDegraded(), scheduler_.options().degraded_probe_ms);
  EXPECT_FALSE(scheduler_.LeaveDegraded().has_value());
  std::vector<LeaseGrant> again = scheduler_.Lease(w, 1);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].run_id, g[0].run_id);  // no attempt was counted against it
  EXPECT_EQ(scheduler_.Progress(7)->failed, 0);
}

// The version fence: the first lease binds the sweep to its worker's
// numerics fingerprint; a worker of another fingerprint (or none) is leased
// none of its runs and told why, naming both builds; the runs keep their
// place in the queue.
TEST_F(SchedulerTest, ASweepIsBoundToTheFingerprintOfItsFirstLease) {
  AddSweep(4);
  auto build = [](const std::string& fingerprint, const std::string& commit) {
    auto b = std::make_shared<ProcessProvenance>();
    b->version = "0.1.0";
    b->git_commit = commit;
    b->fingerprint = fingerprint;
    return b;
  };
  const std::string a =
      scheduler_.RegisterWorker("a", 1, build("aaaaaaaaaaaaaaaa", std::string(40, '1')));
  const std::string b =
      scheduler_.RegisterWorker("b", 1, build("bbbbbbbbbbbbbbbb", std::string(40, '2')));
  const std::string old = scheduler_.RegisterWorker("old", 1);
  EXPECT_EQ(scheduler_.SweepFingerprint(7), "");
  std::vector<LeaseGrant> g = scheduler_.Lease(a, 1);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].run_id, 1);
  EXPECT_EQ(scheduler_.SweepFingerprint(7), "aaaaaaaaaaaaaaaa");

  std::string refused;
  EXPECT_TRUE(scheduler_.Lease(b, 2, &refused).empty());
  EXPECT_NE(refused.find("sweep 's' is bound to numerics fingerprint aaaaaaaaaaaaaaaa"),
            std::string::npos)
      << refused;
  EXPECT_NE(refused.find("mmrl-farm 0.1.0 (111111111111)"), std::string::npos) << refused;
  EXPECT_NE(refused.find("fingerprint bbbbbbbbbbbbbbbb (mmrl-farm 0.1.0 (222222222222))"),
            std::string::npos)
      << refused;
  refused.clear();
  EXPECT_TRUE(scheduler_.Lease(old, 2, &refused).empty());
  EXPECT_NE(refused.find("this worker has no fingerprint"), std::string::npos) << refused;
  EXPECT_EQ(scheduler_.Fence("s", nullptr, "x").empty(), false);
  EXPECT_EQ(scheduler_.Fence("s", build("aaaaaaaaaaaaaaaa", "").get(), "x"), "");

  // The refused workers took nothing: a's next leases continue in order.
  g = scheduler_.Lease(a, 1);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].run_id, 2);
  EXPECT_EQ(scheduler_.Progress(7)->pending, 2);
}

// After a restart the binding comes from the store (BindSweep): the first
// worker to lease does not rebind it.
TEST_F(SchedulerTest, ABindingFromTheStoreFencesTheFirstLease) {
  AddSweep(2);
  ProcessProvenance first;
  first.version = "0.1.0";
  first.fingerprint = "aaaaaaaaaaaaaaaa";
  scheduler_.BindSweep(7, first);
  auto other = std::make_shared<ProcessProvenance>();
  other->fingerprint = "cccccccccccccccc";
  const std::string w = scheduler_.RegisterWorker("w", 1, other);
  std::string refused;
  EXPECT_TRUE(scheduler_.Lease(w, 1, &refused).empty());
  EXPECT_NE(refused.find("unknown commit"), std::string::npos) << refused;
  EXPECT_EQ(scheduler_.SweepFingerprint(7), "aaaaaaaaaaaaaaaa");
}

}  // namespace
}  // namespace mmrl::farm
