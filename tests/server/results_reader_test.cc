// Tests of the read API (server/store/results_reader.h): what ResultsStore
// wrote comes back typed, in key order, and older stores are tolerated.
#include "server/store/results_reader.h"

#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "server/store/results_store.h"
#include "server/store/sqlite.h"

namespace mmrl::store {
namespace {

// A trial row's values, copied out of the callback.
struct Trial {
  int trial = 0, steps = 0, condition = 0;
  std::optional<double> reward, upright;
};
Trial Copy(const TrialRow& t) {
  return {t.trial(), t.steps(), t.condition(), t.reward(), t.upright()};
}

void ExecRaw(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

PlannedRun Plan(const std::string& key, const std::string& experiment, int trials, uint64_t seed) {
  PlannedRun p;
  p.run_key = key;
  p.experiment = experiment;
  p.agent = experiment == "hunting" ? "mmrl" : "mlqc";
  p.seed = seed;
  p.trials = trials;
  p.config_json = absl::StrCat(R"({"seed":)", seed, R"(,"trials":)", trials, "}");
  return p;
}

RunResult Result(int trials, bool pendulum) {
  RunResult r;
  for (int t = 1; t <= trials; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = 10 * t;
    m.reward = t == 2 ? std::numeric_limits<double>::quiet_NaN() : 0.5 * t;
    m.condition = t % 2;
    m.responsibility = {0.25, 0.75};
    m.likelihood = {0.1 * t};  // module 1 reports none
    if (pendulum) {
      m.scalars = {{"upright_time", 1.5 * t}};
      m.module_scalars = {{{"a21", -1.0 * t}, {"b", 2.0 * t}}, {{"a21", 1.0 * t}}};
      if (t == trials) {
        m.trace_columns = {"t", "theta"};
        m.trace = {0, 1, 0.5, 2};
      }
    }
    r.trials.push_back(m);
  }
  r.snapshots = {{trials, 1, "value", {1, 2}}, {trials, 0, "value", {3}}, {1, 0, "model", {4}}};
  return r;
}

class ResultsReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           absl::StrCat("mmrl_results_reader_",
                        ::testing::UnitTest::GetInstance()->current_test_info()->name(), "_",
                        getpid());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "results.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Sweep "s": a done hunting run (5 trials), a done pendulum run (3 trials)
  // and a pending run; plus a standalone done run.
  void WriteStore() {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    const std::vector<PlannedRun> plans = {Plan("hunting/a", "hunting", 5, 1),
                                           Plan("pendulum/b", "pendulum", 3, 2),
                                           Plan("hunting/c", "hunting", 2, 3)};
    absl::StatusOr<int64_t> sweep = (*store)->EnsureSweep("s", "{}", plans);
    ASSERT_TRUE(sweep.ok()) << sweep.status();
    absl::StatusOr<std::vector<RunRow>> runs = (*store)->ListRuns(*sweep);
    ASSERT_TRUE(runs.ok());
    RunResult a = Result(5, false), b = Result(3, true);
    a.run_id = (*runs)[0].run_id;
    b.run_id = (*runs)[1].run_id;
    ASSERT_TRUE((*store)->CommitRuns(std::vector<RunResult>{a, b}).ok());
    ASSERT_TRUE((*store)->InsertCompletedRun(Plan("solo", "hunting", 1, 9), Result(1, false)).ok());
  }

  std::unique_ptr<ResultsReader> Open() {
    absl::StatusOr<std::unique_ptr<ResultsReader>> reader = ResultsReader::Open(path_);
    EXPECT_TRUE(reader.ok()) << reader.status();
    return reader.ok() ? std::move(*reader) : nullptr;
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(ResultsReaderTest, ReadsSweepsAndRuns) {
  WriteStore();
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  EXPECT_EQ(reader->layout().schema_version, kSchemaVersion);
  EXPECT_EQ(reader->layout().upright_column, "upright_time");
  EXPECT_TRUE(reader->layout().has_trial_scalar[TrialScalar("upright_time")]);
  EXPECT_EQ(reader->layout().a21_source, "module_metrics");
  EXPECT_TRUE(reader->layout().has_traces);
  EXPECT_TRUE(*reader->HasSweep("s"));
  EXPECT_FALSE(*reader->HasSweep("nope"));
  EXPECT_EQ(*reader->SweepNames(std::nullopt), std::vector<std::string>{"s"});
  EXPECT_EQ(*reader->CountRunsNotDone(std::nullopt), 1);
  EXPECT_EQ(*reader->CountRunsNotDone("s"), 1);
  absl::StatusOr<std::vector<DoneRunRow>> all = reader->DoneRuns(std::nullopt);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 3u);
  EXPECT_EQ((*all)[0].run_key, "hunting/a");
  EXPECT_EQ((*all)[0].sweep, "s");
  EXPECT_EQ((*all)[0].seed, 1);
  EXPECT_EQ((*all)[0].trials, 5);
  EXPECT_EQ((*all)[0].config_json, R"({"seed":1,"trials":5})");
  EXPECT_EQ((*all)[0].config_without_seed, R"({"trials":5})");
  EXPECT_EQ((*all)[2].run_key, "solo");
  EXPECT_EQ((*all)[2].sweep, "");
  EXPECT_EQ(reader->DoneRuns("s")->size(), 2u);
}

TEST_F(ResultsReaderTest, ReadsARunsRowsInOrder) {
  WriteStore();
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  ASSERT_TRUE(reader->BeginRead().ok());
  const std::vector<DoneRunRow> runs = *reader->DoneRuns("s");
  std::vector<Trial> trials;
  ASSERT_TRUE(
      reader->ForEachTrial(runs[0].run_id, [&](const TrialRow& t) { trials.push_back(Copy(t)); })
          .ok());
  ASSERT_EQ(trials.size(), 5u);
  for (int t = 1; t <= 5; ++t) {
    EXPECT_EQ(trials[t - 1].trial, t);
    EXPECT_EQ(trials[t - 1].steps, 10 * t);
    EXPECT_EQ(trials[t - 1].condition, t % 2);
    EXPECT_FALSE(trials[t - 1].upright.has_value());  // a hunting run
  }
  EXPECT_FALSE(trials[1].reward.has_value());  // NaN was stored as NULL
  EXPECT_EQ(*trials[2].reward, 1.5);

  std::vector<ModuleTrialRow> modules;
  ASSERT_TRUE(reader
                  ->ForEachModuleTrial(runs[0].run_id, 4,
                                       [&](const ModuleTrialRow& m) { modules.push_back(m); })
                  .ok());
  ASSERT_EQ(modules.size(), 4u);  // trials 4 and 5, modules 0 and 1
  EXPECT_EQ(modules[0].trial, 4);
  EXPECT_EQ(modules[0].module, 0);
  EXPECT_EQ(*modules[0].likelihood, 0.1 * 4);
  EXPECT_FALSE(modules[1].likelihood.has_value());

  std::vector<std::string> metrics;
  ASSERT_TRUE(reader
                  ->ForEachA21AndB(runs[1].run_id,
                                   [&](const ModuleMetricRow& m) {
                                     metrics.push_back(absl::StrCat(m.trial, ":", m.module, ":",
                                                                    std::string(m.name), "=",
                                                                    *m.value));
                                   })
                  .ok());
  ASSERT_EQ(metrics.size(), 9u);
  EXPECT_EQ(metrics[0], "1:0:a21=-1");
  EXPECT_EQ(metrics[1], "1:0:b=2");
  EXPECT_EQ(metrics[2], "1:1:a21=1");
  std::vector<Trial> pendulum;
  ASSERT_TRUE(
      reader->ForEachTrial(runs[1].run_id, [&](const TrialRow& t) { pendulum.push_back(Copy(t)); })
          .ok());
  ASSERT_EQ(pendulum.size(), 3u);
  EXPECT_EQ(*pendulum[2].upright, 4.5);

  EXPECT_EQ(*reader->LatestSnapshotTrial(runs[0].run_id, "value"), std::optional<int>(5));
  EXPECT_EQ(*reader->LatestSnapshotTrial(runs[0].run_id, "prediction"), std::nullopt);
  EXPECT_EQ(*reader->SnapshotTrials(runs[0].run_id), (std::vector<int>{1, 5}));
  const std::vector<SnapshotRow> snapshots = *reader->Snapshots(runs[0].run_id, 5);
  ASSERT_EQ(snapshots.size(), 2u);
  EXPECT_EQ(snapshots[0].module, 0);  // (kind, module) order
  EXPECT_EQ(snapshots[0].data, "[3]");
  EXPECT_EQ(snapshots[1].kind, "value");

  EXPECT_EQ(*reader->LatestTraceTrial(runs[0].run_id), std::nullopt);
  EXPECT_EQ(*reader->LatestTraceTrial(runs[1].run_id), std::optional<int>(3));
  const std::optional<TraceRow> trace = *reader->Trace(runs[1].run_id, 3);
  ASSERT_TRUE(trace.has_value());
  EXPECT_EQ(trace->columns, R"(["t","theta"])");
  EXPECT_EQ(trace->data, "[0,1,0.5,2]");
  ASSERT_TRUE(reader->EndRead().ok());
}

TEST_F(ResultsReaderTest, SummariesOfASweep) {
  WriteStore();
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  const std::vector<FinalWindowMean> means = *reader->FinalWindowMeans("s");
  ASSERT_EQ(means.size(), 2u);
  EXPECT_EQ(means[0].run_key, "hunting/a");
  EXPECT_EQ(means[0].mean, 50);  // the last fifth of 5 trials: trial 5's steps
  EXPECT_EQ(means[1].run_key, "pendulum/b");
  EXPECT_EQ(means[1].mean, 1.5);  // trial 3's reward
  const ResultsReader::TrialScan scan = *reader->ScanTrials();
  EXPECT_EQ(scan.rows, 9);
  EXPECT_EQ(scan.steps, 150 + 60 + 10);
}

TEST_F(ResultsReaderTest, ToleratesOlderStores) {
  WriteStore();
  // A version-1 store of an older build: no v3 tables, t_up and module_trials.a21 instead.
  ExecRaw(path_,
          "DROP TABLE traces; DROP TABLE module_metrics; DROP TABLE trial_metrics; "
          "DROP TABLE provenance; "
          "ALTER TABLE trials RENAME COLUMN upright_time TO t_up; "
          "ALTER TABLE module_trials ADD COLUMN a21 REAL; UPDATE module_trials SET a21 = module; "
          "PRAGMA user_version = 1");
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  EXPECT_EQ(reader->layout().schema_version, 1);
  EXPECT_EQ(reader->layout().upright_column, "t_up");
  EXPECT_TRUE(reader->layout().has_trial_scalar[TrialScalar("upright_time")]);
  EXPECT_EQ(reader->layout().a21_source, "module_trials.a21");
  EXPECT_FALSE(reader->layout().has_traces);
  const std::vector<DoneRunRow> runs = *reader->DoneRuns("s");
  int uprights = 0, a21 = 0;
  ASSERT_TRUE(reader
                  ->ForEachTrial(runs[1].run_id,
                                 [&](const TrialRow& t) { uprights += t.upright().has_value(); })
                  .ok());
  EXPECT_EQ(uprights, 3);
  ASSERT_TRUE(reader
                  ->ForEachA21AndB(runs[1].run_id,
                                   [&](const ModuleMetricRow& m) {
                                     EXPECT_EQ(m.name, "a21");
                                     ++a21;
                                   })
                  .ok());
  EXPECT_EQ(a21, 6);
  EXPECT_EQ(*reader->LatestTraceTrial(runs[1].run_id), std::nullopt);
  // No provenance table: every done run is of unknown provenance.
  EXPECT_FALSE(reader->layout().has_provenance);
  absl::StatusOr<std::vector<BuildGroup>> builds = reader->BuildSummary(std::nullopt);
  ASSERT_TRUE(builds.ok()) << builds.status();
  ASSERT_EQ(builds->size(), 1u);
  EXPECT_FALSE((*builds)[0].known);
  EXPECT_EQ((*builds)[0].runs, 3);
}

// The builds of the done runs: grouped by build (not by host, pid, threads or
// timing), in the order of their first run, runs without provenance apart.
TEST_F(ResultsReaderTest, BuildSummaryGroupsRunsByBuild) {
  auto clean = std::make_shared<ProcessProvenance>();
  clean->version = "0.1.0";
  clean->git_commit = std::string(40, 'a');
  clean->fingerprint = "00000000000000aa";
  clean->host = "h1";
  auto other_host = std::make_shared<ProcessProvenance>(*clean);
  other_host->host = "h2";
  other_host->pid = 99;
  auto dirty = std::make_shared<ProcessProvenance>(*clean);
  dirty->git_dirty = true;
  dirty->diff_hash = "0123456789abcdef";
  dirty->fingerprint = "00000000000000bb";
  {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    std::vector<PlannedRun> plans;
    for (int i = 0; i < 5; ++i) plans.push_back(Plan(absl::StrCat("r", i), "hunting", 1, i));
    absl::StatusOr<int64_t> sweep = (*store)->EnsureSweep("s", "{}", plans);
    ASSERT_TRUE(sweep.ok()) << sweep.status();
    absl::StatusOr<std::vector<RunRow>> runs = (*store)->ListRuns(*sweep);
    ASSERT_TRUE(runs.ok());
    const std::shared_ptr<const ProcessProvenance> by_run[] = {clean, dirty, nullptr, other_host,
                                                               nullptr};
    for (int i = 0; i < 5; ++i) {
      RunResult r = Result(1, false);
      r.run_id = (*runs)[static_cast<size_t>(i)].run_id;
      r.provenance.process = by_run[i];
      r.provenance.threads = i + 1;
      r.provenance.started_unix_ms = 1000 * (i + 1);
      r.provenance.finished_unix_ms = 1000 * (i + 2);
      ASSERT_TRUE((*store)->CommitRuns(std::span(&r, 1)).ok());
    }
  }
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  EXPECT_TRUE(reader->layout().has_provenance);
  absl::StatusOr<std::vector<BuildGroup>> builds = reader->BuildSummary("s");
  ASSERT_TRUE(builds.ok()) << builds.status();
  ASSERT_EQ(builds->size(), 3u);
  EXPECT_TRUE((*builds)[0].known);
  EXPECT_EQ((*builds)[0].fingerprint, "00000000000000aa");
  EXPECT_FALSE((*builds)[0].git_dirty);
  EXPECT_EQ((*builds)[0].runs, 2);  // runs 0 and 3: one build on two hosts
  EXPECT_EQ((*builds)[0].hosts, 2);
  EXPECT_TRUE((*builds)[1].known);
  EXPECT_TRUE((*builds)[1].git_dirty);
  EXPECT_EQ((*builds)[1].diff_hash, "0123456789abcdef");
  EXPECT_EQ((*builds)[1].runs, 1);
  EXPECT_FALSE((*builds)[2].known);  // runs 2 and 4
  EXPECT_EQ((*builds)[2].runs, 2);
  EXPECT_TRUE(reader->BuildSummary("nope")->empty());
}

// A sweep's runs as (run key, status), for the dry runs' plan difference.
TEST_F(ResultsReaderTest, SweepRunsListsKeysAndStatuses) {
  WriteStore();
  std::unique_ptr<ResultsReader> reader = Open();
  ASSERT_NE(reader, nullptr);
  absl::StatusOr<std::vector<std::pair<std::string, std::string>>> runs = reader->SweepRuns("s");
  ASSERT_TRUE(runs.ok()) << runs.status();
  EXPECT_EQ(*runs, (std::vector<std::pair<std::string, std::string>>{
                       {"hunting/a", "done"}, {"pendulum/b", "done"}, {"hunting/c", "pending"}}));
  EXPECT_TRUE(reader->SweepRuns("nope")->empty());
}

// Read-only media: the immutable open (what Db::OpenForReading falls back to
// when SQLite cannot create the WAL's -shm file) reads the store and creates
// nothing beside it; it refuses, saying how to read it, when the -wal holds
// changes the database file lacks. What this proves: the immutable path
// itself (forced; as root a directory cannot be made read-only for us, see
// farm_integration.sh's read-only scenario for a read-only mount), and that
// the normal path reads the same store.
TEST_F(ResultsReaderTest, ImmutableOpenReadsWithoutCreatingFilesAndRefusesAnUnmergedWal) {
  WriteStore();  // its writer closed: the WAL is checkpointed and removed
  ASSERT_FALSE(std::filesystem::exists(path_ + "-wal"));
  ASSERT_FALSE(std::filesystem::exists(path_ + "-shm"));
  {
    bool immutable = false;
    absl::StatusOr<Db> db = Db::OpenForReading(path_, &immutable, /*force_immutable=*/true);
    ASSERT_TRUE(db.ok()) << db.status();
    EXPECT_TRUE(immutable);
    EXPECT_EQ(*db->QueryInt64("SELECT count(*) FROM runs"), 4);
    EXPECT_EQ(db->path(), path_);
  }
  EXPECT_FALSE(std::filesystem::exists(path_ + "-wal"));
  EXPECT_FALSE(std::filesystem::exists(path_ + "-shm"));
  // A writer that keeps its changes in the -wal (its connection open).
  absl::StatusOr<std::unique_ptr<ResultsStore>> writer = ResultsStore::Open(path_);
  ASSERT_TRUE(writer.ok()) << writer.status();
  const std::vector<PlannedRun> later = {Plan("later/x", "hunting", 1, 5)};
  ASSERT_TRUE((*writer)->EnsureSweep("later", "{}", later).ok());
  ASSERT_GT(std::filesystem::file_size(path_ + "-wal"), 0u);
  absl::StatusOr<Db> refused = Db::OpenForReading(path_, nullptr, /*force_immutable=*/true);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find("copy both files to a writable directory"),
            std::string::npos)
      << refused.status();
  // Where the -shm can be made the normal open reads the changes too.
  bool immutable = true;
  absl::StatusOr<Db> normal = Db::OpenForReading(path_, &immutable);
  ASSERT_TRUE(normal.ok()) << normal.status();
  EXPECT_FALSE(immutable);
  EXPECT_EQ(*normal->QueryInt64("SELECT count(*) FROM runs"), 5);
}

TEST_F(ResultsReaderTest, RefusesWhatIsNotAStore) {
  ExecRaw(path_, "CREATE TABLE runs(x); CREATE TABLE trials(y)");
  absl::StatusOr<std::unique_ptr<ResultsReader>> reader = ResultsReader::Open(path_);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(reader.status().message().find("table runs has no column run_id"), std::string::npos)
      << reader.status();
  // Read-only: a missing file is not created.
  EXPECT_FALSE(ResultsReader::Open((dir_ / "missing.db").string()).ok());
  EXPECT_FALSE(std::filesystem::exists(dir_ / "missing.db"));
}

}  // namespace
}  // namespace mmrl::store
