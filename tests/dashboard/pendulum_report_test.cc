// The report on a small *real* pendulum store: short MLQC and actor-critic
// runs executed and recorded by `mmrl run` (schema version 3: upright_time,
// module_metrics, traces, 'model' snapshots), then read back by the report.
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "client/cli.h"
#include "core/pendulum/mlqc_snapshot.h"
#include "core/pendulum/optimum.h"
#include "dashboard/analysis.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/sections/fig7.h"
#include "dashboard/sections/fig8.h"
#include "tests/dashboard/report_test_util.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;
using testing::Claim;
using testing::Cli;
using testing::Section;
using testing::SqlDouble;

class PendulumReportTest : public ::testing::Test {
 protected:
  // A store of its own per test: ctest runs the tests of this suite as
  // separate processes in parallel.
  void SetUp() override {
    const fs::path dir =
        fs::path(::testing::TempDir()) /
        ("pendulum_report_" +
         std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    db_ = new std::string((dir / "p.db").string());
    const std::vector<std::vector<std::string>> runs = {
        {"--agent", "mlqc", "--set", "modules=2", "--trials", "4", "--trace-trial", "4",
         "--snapshot-trial", "1"},
        {"--agent", "mlqc", "--set", "modules=4", "--trials", "3"},
        {"--agent", "mlqc", "--set", "modules=8", "--trials", "3"},
        {"--agent", "actor-critic", "--trials", "3"},
        // Figure 8: a switch after trial 50 (1-s trials keep it short).
        {"--agent", "mlqc", "--set", "modules=4", "--set", "switch_trial=50", "--set",
         "trial_time=1", "--trials", "52", "--snapshot-trial", "50"},
    };
    for (const auto& extra : runs) {
      std::vector<std::string> args = {"run",  "--experiment", "pendulum", "--seed",      "1",
                                       "--db", *db_,           "--set",    "trial_time=5"};
      args.insert(args.end(), extra.begin(), extra.end());
      std::string err;
      ASSERT_EQ(Cli(args, &err), kExitOk) << err;
    }
  }
  void TearDown() override { delete db_; }
  std::string* db_ = nullptr;
};

TEST_F(PendulumReportTest, ReadsTheRealSchema) {
  absl::StatusOr<ReportData> data = LoadReportData(*db_, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_EQ(data->upright_column, "upright_time");
  EXPECT_EQ(data->a21_source, "module_metrics");
  ASSERT_EQ(data->runs.size(), 5u);
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& r = data->runs[i];
    const RunAggregate& a = data->aggregates[i];
    EXPECT_EQ(r.experiment, "pendulum");
    EXPECT_FALSE(std::isnan(a.trials_to_criterion)) << r.run_key;
    EXPECT_EQ(a.successes_t_up,
              SqlDouble(*db_, "SELECT count(*) FROM trials WHERE upright_time >= 10 AND run_id = " +
                                  std::to_string(r.run_id)));
    ASSERT_EQ(a.trial_reward.size(), static_cast<size_t>(r.trials));
    EXPECT_DOUBLE_EQ(a.trial_reward[0],
                     SqlDouble(*db_, "SELECT reward FROM trials WHERE trial = 1 AND run_id = " +
                                         std::to_string(r.run_id)));
    if (r.agent == "mlqc") {
      ASSERT_EQ(static_cast<int>(a.a21.size()), r.modules) << r.run_key;
      EXPECT_DOUBLE_EQ(
          a.a21[0][r.trials - 1],
          SqlDouble(*db_,
                    "SELECT value FROM module_metrics WHERE name = 'a21' AND "
                    "module = 0 AND trial = " +
                        std::to_string(r.trials) + " AND run_id = " + std::to_string(r.run_id)));
    } else {
      EXPECT_TRUE(a.a21.empty());
    }
  }
  ASSERT_TRUE(data->trace.has_value());
  EXPECT_EQ(data->runs[data->trace->run].modules, 2);
  EXPECT_EQ(data->trace->trial, 4);
  ASSERT_EQ(data->trace->columns.size(), 6u);
  EXPECT_EQ(data->trace->columns[5], "lambda_1");
  EXPECT_EQ(data->trace->data.size(), 6u * 500u);  // 5 s at dt = 0.01
  int models = 0;
  for (const ReportData::GroupSnapshots& gs : data->other_snapshots) {
    for (const SnapshotArray& s : gs.arrays) {
      if (s.kind == pendulum::kModelSnapshot.kind) {
        EXPECT_EQ(s.values.size(), static_cast<size_t>(pendulum::mlqc_model::kLength));
        ++models;
      }
    }
  }
  EXPECT_GT(models, 0);
  const Figure7Groups f7 = PickFigure7Groups(*data);
  for (int g : f7.mlqc) EXPECT_GE(g, 0);
  EXPECT_GE(f7.ac, 0);
  const int f8 = PickFigure8Group(*data);
  ASSERT_GE(f8, 0);
  const Figure8Split split = MeasureFigure8(*data, f8);
  EXPECT_EQ(split.switch_trial, 50);
  EXPECT_EQ(split.n, 1);
  EXPECT_EQ(split.reward.n, 1);
  EXPECT_EQ(split.reward_first, 41);
}

TEST_F(PendulumReportTest, PendulumSectionsAndScorecardArePopulated) {
  absl::StatusOr<ReportData> data = LoadReportData(*db_, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  const std::vector<GroupStats> stats = ComputeGroupStats(*data);
  const std::vector<ClaimResult> claims = ComputeSectionRows(*data, stats);
  for (const char* text :
       {"MLQC(2) learns the swing-up", "MLQC(4) learns the swing-up", "MLQC(8) learns the swing-up",
        "MLQC(2) learns fastest", "actor-critic is much slower", "faster than the actor-critic",
        "take both signs of a21", "split 2+2", "short pendulum {1,1}"}) {
    const ClaimResult* c = Claim(claims, text);
    ASSERT_NE(c, nullptr) << text;
    EXPECT_TRUE(c->verdict == Verdict::kHeld || c->verdict == Verdict::kNotHeld)
        << text << ": " << VerdictText(c->verdict) << " " << c->measured;
    EXPECT_FALSE(c->measured.empty()) << text;
  }
  // The rows added for Figures 5, 6 and 8's goals exist on a real store; with
  // nobody learning (below), Figures 5 and 6 are not measurable, and the
  // 52-trial Figure 8 run has trials after its switch to measure.
  for (const char* text :
       {"With 2 modules", "With 8 modules", "keeps the swing-up", "torque gain b",
        "cover the 4 regimes", "keeps swinging up after", "long pendulum {0.2,10}"}) {
    const ClaimResult* c = Claim(claims, text);
    ASSERT_NE(c, nullptr) << text;
    EXPECT_NE(c->verdict, Verdict::kNotRun) << text << ": " << c->measured;
    EXPECT_FALSE(c->measured.empty()) << text;
  }
  EXPECT_EQ(Claim(claims, "With 2 modules")->verdict, Verdict::kNotMeasurable);
  // 5-s trials cannot reach 10 s upright: nobody learns, L = never.
  const ClaimResult* mlqc2 = Claim(claims, "MLQC(2) learns the swing-up");
  ASSERT_NE(mlqc2, nullptr);
  EXPECT_NE(mlqc2->measured.find("0/1 learned"), std::string::npos) << mlqc2->measured;
  ReportSummary summary;
  const std::string html = RenderReport(*data, &summary);
  for (const char* id : {"fig4", "fig5", "fig7", "fig8"}) {
    const std::string section = Section(html, id);
    ASSERT_FALSE(section.empty()) << id;
    EXPECT_EQ(section.find("not run"), std::string::npos) << id << ": " << section.substr(0, 600);
    EXPECT_NE(section.find("class=\"chart\""), std::string::npos) << id;
  }
  // Figure 4: 2 charts; 5/6: 3 groups; 7: 1; 8: a21, average reward, sections.
  EXPECT_GE(summary.charts, 2 + 3 + 1 + 3);
}

// The task's optimum (dashboard/pendulum_optimum.h) is solved for each run's
// stored environment: the 5-s trials of Figure 7's runs under b1's R = 0.05,
// and both pendulums of the Figure 8 run's 1-s trials; drawn and quoted only
// when asked for (optimum_nodes > 0).
TEST_F(PendulumReportTest, TaskOptimumIsSolvedForTheStoredEnvironment) {
  absl::StatusOr<ReportData> data = LoadReportData(*db_, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  const std::vector<GroupStats> stats = ComputeGroupStats(*data);
  const std::vector<ClaimResult> without = ComputeSectionRows(*data, stats);
  const ClaimResult* plain = Claim(without, "MLQC(2) learns the swing-up");
  ASSERT_NE(plain, nullptr);
  EXPECT_EQ(plain->measured.find("task optimum"), std::string::npos) << plain->measured;
  EXPECT_EQ(Section(RenderReport(*data, nullptr), "fig7").find("Dash-dotted"), std::string::npos);

  data->optimum_nodes = 24;  // coarse: the test checks the plumbing, not the value
  pendulum::PendulumOptions fig7_env;
  fig7_env.trial_time = 5;
  fig7_env.R = 0.05;  // the b1 preset's control cost (runner/registry.cc)
  pendulum::OptimumGrid grid;
  grid.theta_nodes = 24;
  grid.omega_nodes = 25;
  grid.torque_levels = 11;
  const double j7 = pendulum::SolveOptimum(fig7_env, 0, grid).j;
  const std::vector<ClaimResult> claims = ComputeSectionRows(*data, stats);
  const ClaimResult* mlqc2 = Claim(claims, "MLQC(2) learns the swing-up");
  ASSERT_NE(mlqc2, nullptr);
  EXPECT_NE(mlqc2->measured.find(absl::StrFormat("task optimum {1, 1}: J %.2f,", j7)),
            std::string::npos)
      << mlqc2->measured;
  const ClaimResult* split = Claim(claims, "split 2+2");
  ASSERT_NE(split, nullptr);
  EXPECT_NE(split->measured.find("task optimum {0.2, 10}: J"), std::string::npos)
      << split->measured;
  EXPECT_NE(split->measured.find("of 1 s up"), std::string::npos) << split->measured;
  const std::string html = RenderReport(*data, nullptr);
  EXPECT_NE(
      Section(html, "fig7").find(absl::StrFormat("optimum J %.2f (R = 0.05, 5-s trials)", j7)),
      std::string::npos);
  EXPECT_NE(Section(html, "fig8").find("optimum {0.2, 10}: average reward"), std::string::npos);
}

// The assumption search lists, per open claim, the arms that can test it: none
// for Figure 7's (every MLQC run here has fewer than the 100 trials L is
// counted within), the one Figure 8 arm for Figure 8's, with its task's limit.
TEST_F(PendulumReportTest, AssumptionSearchCountsTheArmsThatCanTestEachClaim) {
  absl::StatusOr<ReportData> data = LoadReportData(*db_, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  data->optimum_nodes = 24;
  const std::string search = Section(RenderReport(*data, nullptr), "search");
  ASSERT_FALSE(search.empty());
  const size_t reliable = search.find("MLQC(2) learns reliably");
  const size_t fastest = search.find("MLQC(2) learns fastest");
  const size_t swung = search.find("The long pendulum {0.2,10} is swung up");
  ASSERT_NE(reliable, std::string::npos);
  ASSERT_NE(fastest, std::string::npos);
  ASSERT_NE(swung, std::string::npos);
  EXPECT_NE(search.substr(reliable, fastest - reliable).find("No arm of this store can test it"),
            std::string::npos);
  const std::string fig8 = search.substr(swung);
  EXPECT_NE(fig8.find("1 arm(s), 1 runs tried; no arm makes it hold"), std::string::npos) << fig8;
  EXPECT_NE(fig8.find("The task&#39;s limit ({0.2, 10}, 1-s trials"), std::string::npos) << fig8;
}

// An older store (before schema version 3) has no upright_time, module_metrics
// or traces: the report still loads, and says so instead of guessing.
TEST_F(PendulumReportTest, OlderStoreWithoutPendulumTablesIsToleratedAndSaysSo) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db_->c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h,
                         "DROP VIEW run_summary; DROP VIEW run_config; "  // v5's views
                         "DROP TABLE traces; DROP TABLE module_metrics; DROP TABLE trial_metrics; "
                         "ALTER TABLE trials DROP COLUMN upright_time;",
                         nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(h);
  sqlite3_close(h);
  absl::StatusOr<ReportData> data = LoadReportData(*db_, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_EQ(data->upright_column, "");
  EXPECT_EQ(data->a21_source, "");
  EXPECT_FALSE(data->trace.has_value());
  const std::vector<ClaimResult> claims = ComputeSectionRows(*data, ComputeGroupStats(*data));
  const ClaimResult* c = Claim(claims, "MLQC(2) learns the swing-up");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->verdict, Verdict::kNotMeasurable);
  const ClaimResult* split = Claim(claims, "split 2+2");
  ASSERT_NE(split, nullptr);
  EXPECT_EQ(split->verdict, Verdict::kNotMeasurable);
  const std::string html = RenderReport(*data, nullptr);
  EXPECT_NE(Section(html, "fig4").find("no traces table"), std::string::npos);
}

}  // namespace
}  // namespace mmrl::dashboard
