// The store's views (server/store/views.cc, README.md "Views"): run_summary's
// statistics equal the claims' per-run statistics (claims::RunStatistic) on
// the same trials, run_config holds every configuration field with enums in
// the sweep files' lower case, and a store migrated from version 5 gets the
// views of a fresh one.
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "claims/evaluate.h"
#include "mmrl/v1/sweep.pb.h"
#include "runner/config.h"
#include "runner/config_fields.h"
#include "server/store/results_reader.h"
#include "server/store/results_store.h"
#include "server/store/tables.h"

namespace mmrl::store {
namespace {

namespace fs = std::filesystem;

class ViewsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::path(::testing::TempDir()) /
        ("views_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "v.db").string();
  }

  // A done run of (experiment, agent) with the given per-trial steps, rewards
  // and upright seconds (NaN: NULL), and its trials as claims reads them.
  int64_t AddRun(ResultsStore& store, const std::string& experiment, const std::string& agent,
                 const std::vector<int>& steps, const std::vector<double>& reward,
                 const std::vector<double>& upright) {
    absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec(experiment, agent);
    EXPECT_TRUE(spec.ok());
    spec->set_seed(static_cast<uint64_t>(++seed_));
    spec->set_trials(static_cast<int>(steps.size()));
    if (experiment == "hunting") {
      EXPECT_TRUE(runner::ApplyOverride(&*spec, "catch_rule", "hunter_first").ok());
    }
    EXPECT_TRUE(runner::Resolve(&*spec).ok());
    PlannedRun plan{absl::StrCat(experiment, "/", agent, "/seed=", seed_),
                    experiment,
                    agent,
                    spec->seed(),
                    spec->trials(),
                    runner::ToJson(*spec)};
    RunResult result;
    claims::RunTrials trials{experiment, {}, {}, {}, {}};
    for (size_t t = 0; t < steps.size(); ++t) {
      TrialMetrics m;
      m.trial = static_cast<int>(t + 1);
      m.steps = steps[t];
      m.reward = reward[t];
      if (!upright.empty()) m.scalars.push_back({"upright_time", upright[t]});
      result.trials.push_back(m);
      trials.steps.push_back(steps[t]);
      trials.reward.push_back(reward[t]);
      if (!upright.empty()) trials.upright.push_back(upright[t]);
    }
    absl::StatusOr<int64_t> id = store.InsertCompletedRun(plan, result);
    EXPECT_TRUE(id.ok()) << id.status();
    expected_[*id] = trials;
    return *id;
  }

  fs::path dir_;
  std::string path_;
  int seed_ = 0;
  std::map<int64_t, claims::RunTrials> expected_;
};

v1::Statistic Kind(v1::Statistic::Kind kind) {
  v1::Statistic s;
  s.set_kind(kind);
  return s;
}

TEST_F(ViewsTest, RunSummaryEqualsTheClaimsStatistics) {
  const double nan = std::nan("");
  {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    // Hunting: never under 10 steps; reaching it in the second epoch; 7 trials.
    std::vector<int> slow(600, 40), fast(600, 40), few = {9, 8, 7, 6, 5, 4, 3};
    for (int t = 200; t < 600; ++t) fast[t] = t < 400 ? 10 : 5;
    AddRun(**store, "hunting", "mmrl", slow, std::vector<double>(600, -40), {});
    AddRun(**store, "hunting", "flat-q", fast, std::vector<double>(600, -5), {});
    AddRun(**store, "hunting", "cql", few, std::vector<double>(7, 1), {});
    // Pendulum: learns at trial 3 (after a NULL upright broke the first
    // streak), never; a NULL reward in the final window (trials 9-10).
    AddRun(**store, "pendulum", "mlqc", std::vector<int>(10, 2000),
           {1, 2, 3, 4, 5, 6, 7, 8, 9, nan}, {12, nan, 11, 11, 12, 13, 0, 0, 0, 0});
    AddRun(**store, "pendulum", "actor-critic", std::vector<int>(5, 2000), {-5, -5, -5, -5, -2},
           {0, 0, 0, 0, 0});
  }
  absl::StatusOr<std::unique_ptr<ResultsReader>> reader = ResultsReader::Open(path_);
  ASSERT_TRUE(reader.ok()) << reader.status();
  int rows = 0;
  ASSERT_TRUE((*reader)
                  ->ForEachRunSummary(
                      {},
                      [&](const RunSummaryRow& r) {
                        ++rows;
                        const claims::RunTrials& t = expected_.at(r.run_id);
                        const double final = claims::RunStatistic(Kind(v1::Statistic::FINAL), t);
                        const double ttc =
                            claims::RunStatistic(Kind(v1::Statistic::TRIALS_TO_CRITERION), t);
                        const double success =
                            claims::RunStatistic(Kind(v1::Statistic::SUCCESS), t);
                        ASSERT_TRUE(r.final.has_value()) << r.run_key;
                        EXPECT_DOUBLE_EQ(*r.final, final) << r.run_key;
                        if (std::isinf(ttc)) {
                          EXPECT_FALSE(r.trials_to_criterion.has_value()) << r.run_key;
                        } else {
                          ASSERT_TRUE(r.trials_to_criterion.has_value()) << r.run_key;
                          EXPECT_EQ(*r.trials_to_criterion, ttc) << r.run_key;
                        }
                        ASSERT_TRUE(r.success.has_value()) << r.run_key;
                        EXPECT_EQ(*r.success, success == 1) << r.run_key;
                        EXPECT_EQ(r.final_metric, r.experiment == "hunting" ? "steps" : "reward");
                        EXPECT_EQ(r.status, "done");
                      })
                  .ok());
  EXPECT_EQ(rows, 5);
  // The cases are the ones meant: 400 (second epoch), 3 (after the NULL).
  RunFilter one;
  one.run_id = 2;
  ASSERT_TRUE((*reader)
                  ->ForEachRunSummary(
                      one, [&](const RunSummaryRow& r) { EXPECT_EQ(r.trials_to_criterion, 400); })
                  .ok());
  one.run_id = 4;
  ASSERT_TRUE((*reader)
                  ->ForEachRunSummary(one,
                                      [&](const RunSummaryRow& r) {
                                        EXPECT_EQ(r.trials_to_criterion, 3);
                                        EXPECT_EQ(r.success, true);
                                        EXPECT_DOUBLE_EQ(*r.final, 9);  // 9 and NULL
                                      })
                  .ok());
}

// Rows of a query on the file itself (what sqlite3 and pandas see).
std::vector<std::string> Query(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  std::vector<std::string> rows;
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  while (sqlite3_step(st) == SQLITE_ROW) {
    std::string row;
    for (int c = 0; c < sqlite3_column_count(st); ++c) {
      const unsigned char* text = sqlite3_column_text(st, c);
      if (c > 0) row.push_back('|');
      row.append(text ? reinterpret_cast<const char*>(text) : "NULL");
    }
    rows.push_back(row);
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return rows;
}

TEST_F(ViewsTest, RunConfigHoldsEveryFieldWithTheSweepFilesSpelling) {
  {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    AddRun(**store, "hunting", "mmrl", {5, 6}, {1, 1}, {});
  }
  // Every field of the flattened configuration, in the same spelling.
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec("hunting", "mmrl");
  ASSERT_TRUE(spec.ok());
  ASSERT_TRUE(runner::ApplyOverride(&*spec, "catch_rule", "hunter_first").ok());
  absl::StatusOr<std::vector<runner::FlatField>> flat = runner::FlatConfig(*spec);
  ASSERT_TRUE(flat.ok());
  const std::vector<std::string> rows =
      Query(path_, "SELECT scope, key, value FROM run_config WHERE run_id = 1");
  ASSERT_EQ(rows.size(), flat->size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const runner::FlatField& f = (*flat)[i];
    const std::string value = f.value == "true" ? "1" : f.value == "false" ? "0" : f.value;
    const std::string prefix = absl::StrCat(f.scope, "|", f.key, "|");
    ASSERT_EQ(rows[i].substr(0, prefix.size()), prefix);
    const std::string got = rows[i].substr(prefix.size());
    if (f.is_text) {
      EXPECT_EQ(got, value) << f.key;
    } else {  // a number (SQLite prints 1e-12 as 1.0e-12)
      EXPECT_EQ(std::stod(got), std::stod(value)) << f.key;
    }
  }
  EXPECT_EQ(Query(path_, "SELECT value FROM run_config WHERE key = 'catch_rule'"),
            std::vector<std::string>{"hunter_first"});
  EXPECT_EQ(Query(path_,
                  "SELECT json_extract(config, '$.catch_rule'), "
                  "json_extract(config, '$.eta_f') FROM run_summary"),
            std::vector<std::string>{"hunter_first|0.2"});
}

TEST_F(ViewsTest, AVersion5StoreGetsTheViewsAndOlderReadersAnswerWithout) {
  {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_TRUE(store.ok());
    AddRun(**store, "hunting", "flat-q", {7, 7, 7, 7, 7}, {1, 1, 1, 1, 1}, {});
  }
  // Back to version 5: the views, version 7's identity and module_windows (v8)
  // dropped, as a v5 build left it.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h,
                         "DROP VIEW run_summary; DROP VIEW run_config; DROP TABLE sweep_runs; "
                         "DROP TABLE module_windows; DROP TABLE trial_epochs; "
                         "DROP INDEX runs_by_identity; ALTER TABLE runs DROP COLUMN identity; "
                         "PRAGMA user_version = 5",
                         nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(h);
  sqlite3_close(h);
  // The reader answers from the view's SELECT, without the view.
  {
    absl::StatusOr<std::unique_ptr<ResultsReader>> reader = ResultsReader::Open(path_);
    ASSERT_TRUE(reader.ok());
    int rows = 0;
    ASSERT_TRUE((*reader)
                    ->ForEachRunSummary({},
                                        [&](const RunSummaryRow& r) {
                                          ++rows;
                                          EXPECT_EQ(r.final, 7);
                                        })
                    .ok());
    EXPECT_EQ(rows, 1);
  }
  // A writer migrates it: the views are back, as in a fresh store.
  ASSERT_TRUE(ResultsStore::Open(path_).ok());
  EXPECT_EQ(Query(path_, "PRAGMA user_version"),
            std::vector<std::string>{std::to_string(kSchemaVersion)});
  EXPECT_EQ(Query(path_, "SELECT name FROM sqlite_schema WHERE type = 'view' ORDER BY name"),
            (std::vector<std::string>{"run_config", "run_summary"}));
  EXPECT_EQ(Query(path_, "SELECT final, success FROM run_summary"),
            std::vector<std::string>{"7.0|0"});
}

}  // namespace
}  // namespace mmrl::store
