// Tests of the planner (server/store/sweep_plan.h): a fresh sweep is all to
// do, a resubmission gives the same ids and writes nothing, a partly done
// sweep leaves only its undone runs to do, and a changed sweep is refused with
// the store's error (whose message and code the CLI and the farm pass on).
#include "server/store/sweep_plan.h"

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "runner/config.h"
#include "runner/sweep.h"

namespace mmrl::store {
namespace {

constexpr const char* kSweep = R"({"name": "plan", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 3, "trials": 4}]})";
constexpr const char* kChangedSweep = R"({"name": "plan", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 4, "trials": 4}]})";

SweepPlan Expand(const std::string& json) {
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(json);
  EXPECT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<SweepPlan> plan = SweepPlan::Expand(*sweep);
  EXPECT_TRUE(plan.ok()) << plan.status();
  return *std::move(plan);
}

std::unique_ptr<ResultsStore> OpenStore() {
  absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(":memory:");
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

// A result with `trials` empty trials, numbered 1..trials.
RunResult Result(int64_t run_id, int trials) {
  RunResult r;
  r.run_id = run_id;
  r.trials.resize(static_cast<size_t>(trials));
  for (int t = 1; t <= trials; ++t) r.trials[static_cast<size_t>(t - 1)].trial = t;
  return r;
}

std::vector<int64_t> Ids(const RecordedPlan& recorded) {
  std::vector<int64_t> ids;
  for (const RunRow& row : recorded.rows) ids.push_back(row.run_id);
  return ids;
}

TEST(SweepPlanTest, ExpandGivesTheRunsAndTheirPlannedRows) {
  const SweepPlan plan = Expand(kSweep);
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs =
      runner::ExpandSweep(*runner::ParseSweepJson(kSweep));
  ASSERT_TRUE(runs.ok());
  EXPECT_EQ(plan.name(), "plan");
  EXPECT_EQ(plan.spec_json(), runner::CanonicalSweepJson(*runner::ParseSweepJson(kSweep)));
  ASSERT_EQ(plan.runs().size(), 6u);
  ASSERT_EQ(plan.planned().size(), 6u);
  for (size_t i = 0; i < plan.runs().size(); ++i) {
    const runner::ExpandedRun& r = plan.runs()[i];
    EXPECT_EQ(r.run_key, (*runs)[i].run_key);
    const PlannedRun& p = plan.planned()[i];
    EXPECT_EQ(p.run_key, r.run_key);
    EXPECT_EQ(p.experiment, "hunting");
    EXPECT_EQ(p.agent, r.spec.agent());
    EXPECT_EQ(p.seed, r.spec.seed());
    EXPECT_EQ(p.trials, 4);
    EXPECT_EQ(p.config_json, runner::ToJson(r.spec));
  }
}

// A plan expanded from the one it grows (run-sweep's adaptive batches) is
// the plan expanded afresh, row for row: the runs it shares with the earlier
// plan take their JSON from it, and a run under the same key with another
// specification (here 5 trials, not 4) is printed anew.
TEST(SweepPlanTest, ExpandFromTheEarlierPlanGivesTheFreshPlan) {
  const SweepPlan before = Expand(kSweep);
  std::string other_trials = kChangedSweep;
  other_trials.replace(other_trials.find("\"trials\": 4"), 11, "\"trials\": 5");
  std::string other_name = kChangedSweep;
  other_name.replace(other_name.find("\"plan\""), 6, "\"else\"");
  for (const std::string& json : {std::string(kChangedSweep), other_trials, other_name}) {
    const SweepPlan fresh = Expand(json);
    absl::StatusOr<SweepPlan> grown =
        SweepPlan::Expand(*runner::ParseSweepJson(json), runner::kDefaultMaxRunsPerSweep, &before);
    ASSERT_TRUE(grown.ok()) << grown.status();
    ASSERT_EQ(grown->planned().size(), 8u);
    ASSERT_EQ(grown->planned().size(), fresh.planned().size());
    for (size_t i = 0; i < fresh.planned().size(); ++i) {
      const PlannedRun& a = fresh.planned()[i];
      const PlannedRun& b = grown->planned()[i];
      EXPECT_EQ(a.run_key, b.run_key);
      EXPECT_EQ(a.config_json, b.config_json) << a.run_key;
      EXPECT_EQ(b.config_json, runner::ToJson(grown->runs()[i].spec));
    }
  }
}

TEST(SweepPlanTest, ExpandPassesOnTheExpansionsError) {
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(
      R"({"name": "bad", "studies": [{"experiment": "hunting", "agents": [{"agent": "nope"}],
          "seeds": 1, "trials": 1}]})");
  ASSERT_TRUE(sweep.ok());
  const absl::Status expected = runner::ExpandSweep(*sweep).status();
  ASSERT_FALSE(expected.ok());
  EXPECT_EQ(SweepPlan::Expand(*sweep).status(), expected);
}

TEST(SweepPlanTest, AFreshSweepIsAllToDo) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const SweepPlan plan = Expand(kSweep);
  absl::StatusOr<RecordedPlan> recorded = RecordPlan(*store, plan);
  ASSERT_TRUE(recorded.ok()) << recorded.status();
  ASSERT_EQ(recorded->rows.size(), plan.runs().size());
  ASSERT_EQ(recorded->plan_index.size(), plan.runs().size());
  for (size_t i = 0; i < recorded->rows.size(); ++i) {
    const RunRow& row = recorded->rows[i];
    EXPECT_EQ(row.status, "pending");
    EXPECT_EQ(row.sweep_id, recorded->sweep_id);
    EXPECT_EQ(recorded->plan_index[i], i) << "a fresh sweep is stored in the plan's order";
    EXPECT_EQ(row.plan.run_key, plan.runs()[i].run_key);
    EXPECT_EQ(row.plan.config_json, plan.planned()[i].config_json);
  }
  EXPECT_EQ(recorded->ToDo(), (std::vector<size_t>{0, 1, 2, 3, 4, 5}));
}

TEST(SweepPlanTest, AResubmissionGivesTheSameIdsAndWritesNothing) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, Expand(kSweep));
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<RecordedPlan> again = RecordPlan(*store, Expand(kSweep));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->sweep_id, first->sweep_id);
  EXPECT_EQ(Ids(*again), Ids(*first));
  EXPECT_EQ(again->plan_index, first->plan_index);
  EXPECT_EQ(again->ToDo(), first->ToDo());
  absl::StatusOr<std::vector<SweepRow>> sweeps = store->ListSweeps();
  ASSERT_TRUE(sweeps.ok());
  EXPECT_EQ(sweeps->size(), 1u);
}

TEST(SweepPlanTest, APartlyDoneSweepLeavesOnlyItsUndoneRunsToDo) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, Expand(kSweep));
  ASSERT_TRUE(first.ok()) << first.status();
  const std::vector<RunResult> done = {Result(first->rows[1].run_id, 4),
                                       Result(first->rows[4].run_id, 4)};
  ASSERT_TRUE(store->CommitRuns(done).ok());
  ASSERT_TRUE(store->FailRun(first->rows[2].run_id, "crashed").ok());

  absl::StatusOr<RecordedPlan> again = RecordPlan(*store, Expand(kSweep));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(Ids(*again), Ids(*first));
  // A failed run is not done: it runs again.
  EXPECT_EQ(again->ToDo(), (std::vector<size_t>{0, 2, 3, 5}));
  EXPECT_EQ(again->rows[1].status, "done");
  EXPECT_EQ(again->rows[2].status, "failed");
}

// A sweep grows by more seeds (issue 11): the stored runs keep their ids and
// status, the new ones are pending; any other change is refused naming the
// field, and nothing is written.
TEST(SweepPlanTest, ASweepWithMoreSeedsGrowsAndAnyOtherChangeIsRefused) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, Expand(kSweep));
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(first->rows[0].run_id, 4)}).ok());
  absl::StatusOr<RecordedPlan> grown = RecordPlan(*store, Expand(kChangedSweep));
  ASSERT_TRUE(grown.ok()) << grown.status();
  EXPECT_EQ(grown->added, 2u);
  ASSERT_EQ(grown->rows.size(), 8u);
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(grown->rows[i].run_id, first->rows[i].run_id);
  EXPECT_EQ(grown->rows[0].status, "done");
  EXPECT_EQ(grown->ToDo().size(), 7u);
  EXPECT_EQ(grown->rows[7].plan.run_key.substr(grown->rows[7].plan.run_key.rfind('/')), "/seed=4");
  // Resubmitting the grown sweep adds nothing; the old one is now a shrink.
  absl::StatusOr<RecordedPlan> again = RecordPlan(*store, Expand(kChangedSweep));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->added, 0u);
  EXPECT_EQ(RecordPlan(*store, Expand(kSweep)).status(),
            absl::FailedPreconditionError(
                "sweep 'plan' already exists in this database with a different specification: "
                "studies[0].seeds: 4 -> 3 (seeds can only be added); a sweep grows only by more "
                "seeds, grid values, agents or studies: use a new name or a new database"));
  std::string trials = kChangedSweep;
  trials.replace(trials.find("\"trials\": 4"), 11, "\"trials\": 5");
  const absl::Status changed = RecordPlan(*store, Expand(trials)).status();
  EXPECT_TRUE(absl::IsFailedPrecondition(changed)) << changed;
  EXPECT_NE(changed.message().find("studies[0].trials: 4 -> 5"), std::string::npos) << changed;
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(first->sweep_id);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(rows->size(), 8u);
}

// DiffPlan says what RecordPlan would do, and writes nothing: a new sweep
// adds all, a grown one its new runs by study, arm and seed range, the same
// sweep nothing, a changed one is refused with RecordPlan's own message.
TEST(SweepPlanTest, DiffPlanSaysWhatRecordingWouldAddAndKeep) {
  const SweepPlan plan = Expand(kSweep);
  const PlanDiff fresh = DiffPlan(plan, std::nullopt, {});
  EXPECT_FALSE(fresh.stored);
  EXPECT_EQ(fresh.runs_added(), 6);
  EXPECT_EQ(FormatPlanDiff(plan, fresh),
            "sweep plan: new, 6 run(s) to add\n"
            "  + studies[0] (hunting) hunting/flat-q/trials=4: seeds 1-3 (3 runs)\n"
            "  + studies[0] (hunting) hunting/mmrl/trials=4: seeds 1-3 (3 runs)\n");
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, plan);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(first->rows[0].run_id, 4)}).ok());
  std::vector<std::pair<std::string, std::string>> stored;
  const absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(first->sweep_id);
  ASSERT_TRUE(rows.ok()) << rows.status();
  for (const RunRow& row : *rows) {
    stored.emplace_back(row.plan.run_key, row.status);
  }
  const PlanDiff same = DiffPlan(plan, plan.spec_json(), stored);
  EXPECT_EQ(same.runs_added(), 0);
  EXPECT_EQ(FormatPlanDiff(plan, same),
            "sweep plan: unchanged, nothing to add; 6 stored run(s) kept (1 done, 5 not done)\n");
  std::string more = kSweep;
  more.replace(more.find("\"seeds\": 3"), 10, "\"seeds\": 6");
  const SweepPlan grown = Expand(more);
  const PlanDiff grows = DiffPlan(grown, plan.spec_json(), stored);
  EXPECT_TRUE(grows.refused.empty()) << grows.refused;
  EXPECT_EQ(grows.runs_added(), 6);
  EXPECT_EQ(grows.kept_done, 1);
  EXPECT_EQ(grows.kept_other, 5);
  EXPECT_EQ(FormatPlanDiff(grown, grows),
            "sweep plan: grows by 6 run(s); 6 stored run(s) kept (1 done, 5 not done)\n"
            "  + studies[0] (hunting) hunting/flat-q/trials=4: seeds 4-6 (3 runs)\n"
            "  + studies[0] (hunting) hunting/mmrl/trials=4: seeds 4-6 (3 runs)\n");
  std::string trials = kSweep;
  trials.replace(trials.find("\"trials\": 4"), 11, "\"trials\": 5");
  const SweepPlan changed = Expand(trials);
  const PlanDiff refused = DiffPlan(changed, plan.spec_json(), stored);
  EXPECT_EQ(refused.refused, RecordPlan(*store, changed).status().message());
  EXPECT_NE(refused.refused.find("studies[0].trials: 4 -> 5"), std::string::npos);
  // None of it wrote anything.
  EXPECT_EQ(store->ListRuns(first->sweep_id)->size(), 6u);
}

// A sweep of another name that plans runs the store holds: DiffPlan counts
// the added runs it would refer to (done, still to run), and RecordPlan links
// them: no second runs row, the done one not to do again.
TEST(SweepPlanTest, ASecondSweepOfTheSameRunsIsLinkedNotCopied) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const SweepPlan plan = Expand(kSweep);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, plan);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(first->rows[0].run_id, 4)}).ok());
  std::string other = kSweep;
  other.replace(other.find("\"name\": \"plan\""), 14, "\"name\": \"copy\"");
  other.replace(other.find("\"seeds\": 3"), 10, "\"seeds\": 4");
  const SweepPlan copy = Expand(other);
  const StoredStatus status = [&](const std::string& config) -> std::optional<std::string> {
    absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> found = store->FindRun(config);
    if (!found.ok() || !*found) return std::nullopt;
    return (*found)->second;
  };
  const PlanDiff diff = DiffPlan(copy, std::nullopt, {}, status);
  EXPECT_EQ(diff.runs_added(), 8);
  EXPECT_EQ(diff.linked_done, 1);
  EXPECT_EQ(diff.linked_other, 5);
  EXPECT_NE(FormatPlanDiff(copy, diff)
                .find("of the runs to add, 1 are stored and done already and "
                      "5 stored and still to run"),
            std::string::npos)
      << FormatPlanDiff(copy, diff);
  absl::StatusOr<RecordedPlan> second = RecordPlan(*store, copy);
  ASSERT_TRUE(second.ok()) << second.status();
  ASSERT_EQ(second->rows.size(), 8u);
  EXPECT_EQ(second->ToDo().size(), 7u);  // its seed 1 of flat-q is done
  int64_t shared = 0;
  for (const RunRow& row : second->rows) {
    for (const RunRow& mine : first->rows) shared += row.run_id == mine.run_id;
  }
  EXPECT_EQ(shared, 6);
}

TEST(SweepPlanTest, StoredRunsAreJoinedByRunKeyWhateverTheirOrder) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const SweepPlan plan = Expand(kSweep);
  std::vector<PlannedRun> reversed(plan.planned().rbegin(), plan.planned().rend());
  absl::StatusOr<RecordedPlan> stored = RecordPlan(*store, plan.name(), plan.spec_json(), reversed);
  ASSERT_TRUE(stored.ok()) << stored.status();
  // Resumed with the plan in expansion order: row i (stored from reversed[i])
  // is planned run 5 - i.
  absl::StatusOr<RecordedPlan> resumed = RecordPlan(*store, plan);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->plan_index, (std::vector<size_t>{5, 4, 3, 2, 1, 0}));
  for (size_t i = 0; i < resumed->rows.size(); ++i) {
    EXPECT_EQ(resumed->rows[i].plan.run_key, plan.runs()[resumed->plan_index[i]].run_key);
  }
}

TEST(SweepPlanTest, AStoredRunTheSweepLacksIsDataLossUnlessItIsDone) {
  // The same spec stored with other runs (as if the expansion had changed).
  const SweepPlan plan = Expand(kSweep);
  std::vector<PlannedRun> other = plan.planned();
  other[3].run_key = "hunting/flat-q/old";
  {
    std::unique_ptr<ResultsStore> store = OpenStore();
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(RecordPlan(*store, plan.name(), plan.spec_json(), other).ok());
    EXPECT_EQ(RecordPlan(*store, plan).status(),
              absl::DataLossError("stored run 'hunting/flat-q/old' is not in the sweep"));
  }
  // Done, it has nothing left to run; planned run 3, never stored, is not run.
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<RecordedPlan> first = RecordPlan(*store, plan.name(), plan.spec_json(), other);
  ASSERT_TRUE(first.ok()) << first.status();
  const std::vector<RunResult> done = {Result(first->rows[3].run_id, 4)};
  ASSERT_TRUE(store->CommitRuns(done).ok());
  absl::StatusOr<RecordedPlan> resumed = RecordPlan(*store, plan);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->plan_index, (std::vector<size_t>{0, 1, 2, RecordedPlan::kNotPlanned, 4, 5}));
  EXPECT_EQ(resumed->ToDo(), (std::vector<size_t>{0, 1, 2, 4, 5}));
}

TEST(SweepPlanTest, AnInvalidPlanIsInvalidArgumentAndWritesNothing) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  std::vector<PlannedRun> runs = Expand(kSweep).planned();
  runs[2].run_key = runs[1].run_key;
  EXPECT_EQ(RecordPlan(*store, "dup", "{}", runs).status().code(),
            absl::StatusCode::kInvalidArgument);
  absl::StatusOr<std::vector<SweepRow>> sweeps = store->ListSweeps();
  ASSERT_TRUE(sweeps.ok());
  EXPECT_TRUE(sweeps->empty());
}

}  // namespace
}  // namespace mmrl::store
