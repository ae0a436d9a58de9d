// The Scheduler's buffer budgets and semantic checks (server/farm/scheduler.h
// AppendMetrics, AppendBatch, CheckRoom): over a budget is RESOURCE_EXHAUSTED
// and nothing is buffered, other runs and workers are unaffected, counts are
// released when a lease ends and start over with a resent stream; trials and
// snapshots that the run cannot report are INVALID_ARGUMENT, naming the run,
// trial and field. A fake clock, no database.
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "server/farm/codec.h"
#include "server/farm/scheduler.h"

namespace mmrl::farm {
namespace {

// One trial of a hunting flat-Q run: steps 0, condition 0 (valid).
constexpr int64_t kTrialBytes = sizeof(TrialMetrics);

class SchedulerBudgetTest : public ::testing::Test {
 protected:
  // Budgets of 10 trials per run and 15 per worker.
  SchedulerBudgetTest() : scheduler_(&clock_, Options()) {}

  static SchedulerOptions Options() {
    SchedulerOptions o;
    o.lease_ms = 1000;
    o.max_run_bytes = 10 * kTrialBytes;
    o.max_worker_bytes = 15 * kTrialBytes;
    return o;
  }

  static v1::RunSpec Spec(const std::string& experiment, const std::string& agent, int trials) {
    absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec(experiment, agent);
    EXPECT_TRUE(spec.ok()) << spec.status();
    spec->set_trials(trials);
    spec->set_seed(3);
    const absl::Status s = runner::Resolve(&*spec);
    EXPECT_TRUE(s.ok()) << s;
    return *spec;
  }

  // A sweep of `n` runs of `spec`, run ids 1..n.
  void AddSweep(int n, const v1::RunSpec& spec) {
    std::vector<store::RunRow> rows;
    for (int i = 1; i <= n; ++i) {
      store::RunRow row;
      row.run_id = i;
      row.plan.run_key = absl::StrCat("k", i);
      row.plan.trials = spec.trials();
      row.status = "pending";
      rows.push_back(row);
    }
    scheduler_.AddSweep({7, "s", "{}"}, rows, std::vector<v1::RunSpec>(n, spec));
  }

  static std::vector<TrialMetrics> Trials(int first, int n) {
    std::vector<TrialMetrics> t(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) t[static_cast<size_t>(i)].trial = first + i;
    return t;
  }

  absl::Status Append(const std::string& w, const LeaseGrant& g, int first, int n) {
    return scheduler_.AppendMetrics(w, g.run_id, g.epoch, Trials(first, n), {});
  }

  FakeClock clock_;
  Scheduler scheduler_;
};

TEST_F(SchedulerBudgetTest, OverTheRunBudgetIsRefusedAndNothingIsBuffered) {
  AddSweep(2, Spec("hunting", "flat-q", 30));
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const std::string other = scheduler_.RegisterWorker("b", 1);
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  const LeaseGrant h = scheduler_.Lease(other, 1).at(0);
  ASSERT_TRUE(Append(w, g, 1, 8).ok());
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), 8 * kTrialBytes);
  const absl::Status s = Append(w, g, 9, 3);  // 11 trials: over 10
  EXPECT_TRUE(absl::IsResourceExhausted(s)) << s;
  EXPECT_NE(s.message().find("--max-run-bytes"), std::string::npos) << s;
  EXPECT_NE(s.message().find("run 1"), std::string::npos) << s;
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), 8 * kTrialBytes);
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 8 * kTrialBytes);
  // Unchanged: the buffer still continues at trial 9, and takes exactly the room left.
  ASSERT_TRUE(Append(w, g, 9, 2).ok());
  EXPECT_TRUE(absl::IsResourceExhausted(Append(w, g, 11, 1)));
  // Another worker's run is unaffected.
  ASSERT_TRUE(Append(other, h, 1, 10).ok());
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(other), 10 * kTrialBytes);
  // The refusal before decoding says the same, from the message's sizes.
  EXPECT_TRUE(absl::IsResourceExhausted(scheduler_.CheckRoom(w, {{g.run_id, kTrialBytes, false}})));
  EXPECT_TRUE(scheduler_.CheckRoom(w, {{g.run_id, kTrialBytes, true}}).ok());  // a resend
}

TEST_F(SchedulerBudgetTest, OverTheWorkerBudgetIsRefusedAndOtherWorkersAreUnaffected) {
  AddSweep(4, Spec("hunting", "flat-q", 30));
  const std::string w = scheduler_.RegisterWorker("a", 1);  // 2 leases
  const std::string other = scheduler_.RegisterWorker("b", 1);
  const std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  ASSERT_EQ(g.size(), 2u);
  const std::vector<LeaseGrant> h = scheduler_.Lease(other, 2);
  ASSERT_EQ(h.size(), 2u);
  ASSERT_TRUE(Append(w, g[0], 1, 9).ok());
  const absl::Status s = Append(w, g[1], 1, 7);  // 16 for the worker: over 15
  EXPECT_TRUE(absl::IsResourceExhausted(s)) << s;
  EXPECT_NE(s.message().find("--max-worker-bytes"), std::string::npos) << s;
  EXPECT_EQ(scheduler_.BufferedBytesOf(g[1].run_id), 0);
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 9 * kTrialBytes);
  ASSERT_TRUE(Append(w, g[1], 1, 6).ok());
  // The other worker has its own budget.
  ASSERT_TRUE(Append(other, h[0], 1, 9).ok());
  ASSERT_TRUE(Append(other, h[1], 1, 6).ok());
  // A batch is checked as a whole: two entries that fit alone but not together.
  std::vector<Scheduler::MetricsAppend> batch(2);
  batch[0] = {h[0].run_id, h[0].epoch, {}, {}, {}};
  batch[1] = {h[1].run_id, h[1].epoch, {}, {}, {}};
  ASSERT_TRUE(scheduler_.AppendBatch(other, batch).ok());  // empty entries cost nothing
  EXPECT_TRUE(absl::IsResourceExhausted(scheduler_.CheckRoom(
      other, {{h[0].run_id, 9 * kTrialBytes, true}, {h[1].run_id, kTrialBytes, false}})));
}

TEST_F(SchedulerBudgetTest, ABatchOverBudgetBuffersNoneOfItsEntries) {
  AddSweep(2, Spec("hunting", "flat-q", 30));
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const std::vector<LeaseGrant> g = scheduler_.Lease(w, 2);
  ASSERT_EQ(g.size(), 2u);
  std::vector<Scheduler::MetricsAppend> batch(3);
  batch[0] = {g[0].run_id, g[0].epoch, Trials(1, 5), {}, {}};
  batch[1] = {g[0].run_id, g[0].epoch, Trials(6, 5), {}, {}};  // run 1 at 10: fits
  batch[2] = {g[1].run_id, g[1].epoch, Trials(1, 6), {}, {}};  // worker at 16: over
  EXPECT_TRUE(absl::IsResourceExhausted(scheduler_.AppendBatch(w, batch)));
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 0);
  EXPECT_EQ(scheduler_.BufferedBytesOf(g[0].run_id), 0);
  // And a later invalid entry refuses the earlier valid ones too.
  batch[2] = {g[1].run_id, g[1].epoch, Trials(2, 1), {}, {}};  // does not continue the buffer
  EXPECT_TRUE(absl::IsInvalidArgument(scheduler_.AppendBatch(w, batch)));
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 0);
  batch[2] = {g[1].run_id, g[1].epoch, Trials(1, 5), {}, {}};
  ASSERT_TRUE(scheduler_.AppendBatch(w, batch).ok());
  EXPECT_EQ(scheduler_.BufferedBytesOf(g[0].run_id), 10 * kTrialBytes);
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 15 * kTrialBytes);
}

TEST_F(SchedulerBudgetTest, AResentStreamStartsTheRunsCountOver) {
  AddSweep(1, Spec("hunting", "flat-q", 30));
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  ASSERT_TRUE(Append(w, g, 1, 9).ok());
  // Resending trials 1..9 replaces them: 9, not 18.
  ASSERT_TRUE(Append(w, g, 1, 9).ok());
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), 9 * kTrialBytes);
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 9 * kTrialBytes);
  ASSERT_TRUE(Append(w, g, 1, 10).ok());
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 10 * kTrialBytes);
}

TEST_F(SchedulerBudgetTest, CountsAreReleasedWhenTheLeaseEnds) {
  AddSweep(4, Spec("hunting", "flat-q", 2));
  const std::string w = scheduler_.RegisterWorker("a", 2);
  std::vector<LeaseGrant> g = scheduler_.Lease(w, 4);
  ASSERT_EQ(g.size(), 4u);
  for (const LeaseGrant& l : g) ASSERT_TRUE(Append(w, l, 1, 2).ok());
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 8 * kTrialBytes);
  // Committed: held until the commit finishes, then released.
  ASSERT_TRUE(scheduler_.BeginCommit(w, g[0].run_id, g[0].epoch).ok());
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 8 * kTrialBytes);
  scheduler_.FinishCommit(g[0].run_id, absl::OkStatus());
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 6 * kTrialBytes);
  EXPECT_EQ(scheduler_.BufferedBytesOf(g[0].run_id), 0);
  // Failed by the worker.
  ASSERT_TRUE(scheduler_.BeginFail(w, g[1].run_id, g[1].epoch).ok());
  scheduler_.FinishFail(g[1].run_id, absl::OkStatus(), "boom");
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 4 * kTrialBytes);
  // Expired.
  clock_.Advance(600);
  scheduler_.Heartbeat(w, {{g[2].run_id, g[2].epoch}});
  clock_.Advance(600);
  ASSERT_EQ(scheduler_.ExpireLeases().size(), 1u);  // g[3]
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 2 * kTrialBytes);
  // Cancelled.
  EXPECT_GT(scheduler_.Cancel(7), 0);
  EXPECT_EQ(scheduler_.WorkerBufferedBytes(w), 0);
  EXPECT_EQ(scheduler_.BufferedBytesOf(g[2].run_id), 0);
}

TEST_F(SchedulerBudgetTest, TrialsTheRunCannotReportAreInvalidAndNotBuffered) {
  AddSweep(1, Spec("hunting", "flat-q", 5));
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  ASSERT_TRUE(Append(w, g, 1, 2).ok());
  auto refused = [&](TrialMetrics bad, const std::string& field) {
    std::vector<TrialMetrics> trials = {bad};
    const absl::Status s = scheduler_.AppendMetrics(w, g.run_id, g.epoch, std::move(trials), {});
    EXPECT_TRUE(absl::IsInvalidArgument(s)) << s;
    for (const std::string& word : {std::string("run 1"), std::string("trial 3"), field}) {
      EXPECT_NE(s.message().find(word), std::string::npos) << s << " lacks " << word;
    }
    EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), 2 * kTrialBytes);
  };
  TrialMetrics t;
  t.trial = 3;
  t.steps = -7;
  refused(t, "steps");
  t.steps = 0;
  t.condition = 123456;
  refused(t, "condition");
  t.condition = 0;
  t.responsibility = {1.0};  // module rows for a flat-Q run
  refused(t, "responsibility");
  // The buffer still continues at trial 3.
  ASSERT_TRUE(Append(w, g, 3, 3).ok());
}

TEST_F(SchedulerBudgetTest, SnapshotsTheRunCannotTakeOrTakesTwiceAreInvalid) {
  AddSweep(1, Spec("hunting", "flat-q", 5));  // one snapshot: trial 5, module 0, "value"
  const std::string w = scheduler_.RegisterWorker("a", 1);
  const LeaseGrant g = scheduler_.Lease(w, 1).at(0);
  absl::StatusOr<RunResult> honest = runner::ExecuteRun(*g.spec);
  ASSERT_TRUE(honest.ok());
  ASSERT_EQ(honest->snapshots.size(), 1u);
  const ModuleSnapshot snap = honest->snapshots[0];
  ModuleSnapshot bad = snap;
  bad.values.resize(2000, 0.5);  // issue 10 item 2's snapshots
  EXPECT_TRUE(absl::IsInvalidArgument(scheduler_.AppendMetrics(w, g.run_id, g.epoch, {}, {bad})));
  bad = snap;
  bad.trial = 4;
  EXPECT_TRUE(absl::IsInvalidArgument(scheduler_.AppendMetrics(w, g.run_id, g.epoch, {}, {bad})));
  EXPECT_TRUE(
      absl::IsInvalidArgument(scheduler_.AppendMetrics(w, g.run_id, g.epoch, {}, {snap, snap})));
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), 0);
  ASSERT_TRUE(scheduler_.AppendMetrics(w, g.run_id, g.epoch, {}, {snap}).ok());
  const int64_t one = BufferedBytes({}, std::vector<ModuleSnapshot>{snap});
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), one);
  const absl::Status again = scheduler_.AppendMetrics(w, g.run_id, g.epoch, {}, {snap});
  EXPECT_TRUE(absl::IsInvalidArgument(again)) << again;
  EXPECT_NE(again.message().find("already streamed"), std::string::npos) << again;
  // A resent stream starts over, its snapshots with it.
  ASSERT_TRUE(scheduler_.AppendMetrics(w, g.run_id, g.epoch, honest->trials, {snap}).ok());
  EXPECT_EQ(scheduler_.BufferedBytesOf(g.run_id), BufferedBytes(honest->trials, honest->snapshots));
  absl::StatusOr<RunResult> r = scheduler_.BeginCommit(w, g.run_id, g.epoch);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->snapshots.size(), 1u);
}

}  // namespace
}  // namespace mmrl::farm

namespace mmrl::farm {
namespace {

// BufferedBytes from the wire (before decoding) is what the decoded metrics
// are counted at, for every kind of content: module vectors, named scalars,
// module rows, traces, snapshots.
TEST(BufferedBytesTest, TheWireEstimateEqualsTheDecodedCount) {
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec("pendulum", "mlqc");
  ASSERT_TRUE(spec.ok());
  spec->set_trials(3);
  spec->add_trace_trials(2);
  spec->add_snapshot_trials(1);
  ASSERT_TRUE(runner::ApplyOverride(&*spec, "env.trial_time", "1").ok());
  ASSERT_TRUE(runner::Resolve(&*spec).ok());
  absl::StatusOr<RunResult> r = runner::ExecuteRun(*spec);
  ASSERT_TRUE(r.ok()) << r.status();
  v1::RunMetrics wire;
  EncodeTrials(r->trials, &wire);
  for (const ModuleSnapshot& s : r->snapshots) EncodeSnapshot(s, wire.add_snapshots());
  NameTable names;
  std::vector<TrialMetrics> trials;
  ASSERT_TRUE(DecodeTrials(wire, &names, &trials).ok());
  std::vector<ModuleSnapshot> snapshots(r->snapshots.size());
  for (int i = 0; i < wire.snapshots_size(); ++i) {
    ASSERT_TRUE(DecodeSnapshot(wire.snapshots(i), &snapshots[static_cast<size_t>(i)]).ok());
  }
  const int64_t decoded = BufferedBytes(trials, snapshots);
  EXPECT_EQ(BufferedBytes(wire), decoded);
  EXPECT_EQ(BufferedBytes(r->trials, r->snapshots), decoded);
  // At least what the doubles take.
  int64_t doubles = 0;
  for (const TrialMetrics& t : trials) doubles += static_cast<int64_t>(t.trace.size());
  for (const ModuleSnapshot& s : snapshots) doubles += static_cast<int64_t>(s.values.size());
  EXPECT_GT(decoded, 8 * doubles);
}

}  // namespace
}  // namespace mmrl::farm
