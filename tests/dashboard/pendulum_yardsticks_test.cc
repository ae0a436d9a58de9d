// The report's yardsticks on a small real store (runs recorded by `mmrl run`
// and `mmrl run-sweep`): Figure 8 in time (the handover metrics read back and
// drawn), the oracle baselines beside the optimum, and the assumption
// search's held-out replications of a holding arm.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "base/exit_codes.h"
#include "client/cli.h"
#include "dashboard/analysis.h"
#include "dashboard/page.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/stats.h"
#include "tests/dashboard/report_test_util.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;
using testing::Cli;
using testing::Section;
using testing::Sql;
using testing::SqlDouble;

fs::path TestDir() {
  const fs::path dir =
      fs::path(::testing::TempDir()) /
      ("pendulum_yardsticks_" +
       std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Figure 8's schedule, shortened: a switch after trial 2 of 1-s trials.
void RunFigure8Agents(const std::string& db) {
  const std::vector<std::vector<std::string>> runs = {
      {"--agent", "mlqc", "--seed", "1"},
      {"--agent", "mlqc", "--seed", "2"},
      {"--agent", "mlqc-oracle", "--seed", "1"},
      {"--agent", "mlqc-exact", "--seed", "1"},
      {"--agent", "mlqc", "--seed", "3", "--set", "switch_trial=0"},  // stationary
  };
  for (const auto& extra : runs) {
    std::vector<std::string> args = {
        "run",   "--experiment", "pendulum", "--db",           db,      "--trials",     "10",
        "--set", "modules=4",    "--set",    "switch_trial=2", "--set", "trial_time=1", "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::string err;
    ASSERT_EQ(Cli(args, &err), kExitOk) << err;
  }
}

TEST(PendulumYardsticksTest, HandoverMetricsAreReadBackPerTrial) {
  const std::string db = (TestDir() / "f8.db").string();
  RunFigure8Agents(db);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  int switching = 0;
  for (size_t i = 0; i < data->runs.size(); ++i) {
    const RunInfo& r = data->runs[i];
    const RunAggregate& a = data->aggregates[i];
    if (r.switch_trial == 0) {
      EXPECT_TRUE(a.handover_delay.empty()) << r.run_key;
      continue;
    }
    ++switching;
    ASSERT_EQ(a.handover_delay.size(), 10u) << r.run_key;
    ASSERT_EQ(a.false_switches.size(), 10u) << r.run_key;
    for (int t = 1; t <= 10; ++t) {
      const std::string where = absl::StrCat(" WHERE run_id = ", r.run_id, " AND trial = ", t);
      EXPECT_DOUBLE_EQ(a.handover_delay[t - 1],
                       SqlDouble(db, "SELECT value FROM trial_metrics" + where +
                                         " AND name = 'handover_delay'"));
      EXPECT_DOUBLE_EQ(a.false_switches[t - 1],
                       SqlDouble(db, "SELECT value FROM trial_metrics" + where +
                                         " AND name = 'false_switches'"));
    }
  }
  EXPECT_EQ(switching, 4);
}

TEST(PendulumYardsticksTest, Figure8DrawsHandoverAndTheOraclesBesideTheOptimum) {
  const std::string db = (TestDir() / "f8.db").string();
  RunFigure8Agents(db);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  data->optimum_nodes = 24;
  const std::string fig8 = Section(RenderReport(*data, nullptr), "fig8");
  ASSERT_FALSE(fig8.empty());
  for (const char* text :
       {"(f) handover delay after each switch", "(g) false switches per trial", "regime at the end",
        "true slope {0.2, 10} top: +0.98", "true slope {1, 1} bottom: -9.8", "Yardsticks",
        "MLQC(4) told the condition", "MLQC(4) with exact models", "<i>optimum</i>"}) {
    EXPECT_NE(fig8.find(text), std::string::npos) << text;
  }
  // The MLQC(4) row of {1, 1}: the mean over its two seeds of the average
  // reward over the last fifth (trials 9-10) on {1, 1}, from the trials table.
  std::vector<double> per_seed;
  for (int seed : {1, 2}) {
    per_seed.push_back(SqlDouble(
        db, absl::StrCat("SELECT avg(t.reward / (t.steps * 0.01)) FROM trials t JOIN runs r "
                         "USING(run_id) WHERE r.agent = 'mlqc' AND r.seed = ",
                         seed, " AND t.trial >= 9 AND t.condition = 0")));
  }
  const std::string cell = H(FormatMeanInterval(StudentTInterval(per_seed), 3));
  EXPECT_NE(fig8.find("<td>MLQC(4)</td><td>2</td><td>{1, 1}</td><td>" + cell + "</td>"),
            std::string::npos)
      << cell << "\n"
      << fig8.substr(fig8.find("Yardsticks"), 3000);
}

// A holding arm (every seed upright 15 s from trial 1: the trials table is
// edited so) is replicated by the same configuration in another sweep on
// other seeds; a sweep on the same seeds is not a held-out replication.
TEST(PendulumYardsticksTest, SearchProposesAPresetThatHoldsOnHeldOutSeeds) {
  const fs::path dir = TestDir();
  const std::string db = (dir / "s.db").string();
  const auto sweep = [&](const std::string& name, int first_seed) {
    const std::string path = (dir / (name + ".json")).string();
    std::ofstream(path) << R"({"name": ")" << name << R"(", "studies": [{"experiment": "pendulum",
      "agents": [{"agent": "mlqc", "set": {"preset": "b2"}}], "set": {"trial_time": 0.1},
      "seeds": 3, "first_seed": )"
                        << first_seed << R"(, "trials": 100}]})";
    std::string err;
    ASSERT_EQ(Cli({"run-sweep", path, "--db", db, "--quiet"}, &err), kExitOk) << err;
  };
  sweep("arm", 1);
  sweep("heldout", 101);
  sweep("same-seeds", 1);
  Sql(db, "UPDATE trials SET upright_time = 15");
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  data->optimum_nodes = 0;
  const std::string search = Section(RenderReport(*data, nullptr), "search");
  const size_t proposed = search.find("<b>Proposed preset</b>");
  ASSERT_NE(proposed, std::string::npos) << search;
  const std::string p = search.substr(proposed, search.find("</p>", proposed) - proposed);
  EXPECT_NE(p.find("heldout, seeds 101-103: 3/3 learned"), std::string::npos) << p;
  EXPECT_NE(p.find("(holds)"), std::string::npos) << p;
  // The arm's held-out cell never names the sweep on the same seeds.
  const size_t arm_row = search.find("<td>mlqc preset=b2 trial_time=0.1 trials=100 [arm]</td>");
  ASSERT_NE(arm_row, std::string::npos) << search;
  const std::string row = search.substr(arm_row, search.find("</tr>", arm_row) - arm_row);
  EXPECT_NE(row.find("heldout, seeds 101-103"), std::string::npos) << row;
  EXPECT_EQ(row.find("same-seeds"), std::string::npos) << row;
}

}  // namespace
}  // namespace mmrl::dashboard
