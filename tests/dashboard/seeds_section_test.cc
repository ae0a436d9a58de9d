// The "across seeds" section (dashboard/sections/seeds.cc) on a small real
// store: its IQM and probability-of-improvement cells recomputed from the
// trials table, and its profile charts.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "base/exit_codes.h"
#include "client/cli.h"
#include "dashboard/page.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/stats.h"
#include "tests/dashboard/report_test_util.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;
using testing::SqlDouble;

TEST(SeedsSectionTest, IqmAndImprovementFollowTheStoredFinals) {
  const fs::path dir = fs::path(::testing::TempDir()) / "seeds_section";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "s.db").string(), sweep = (dir / "s.json").string();
  std::ofstream(sweep) << R"({"name": "figure-seeds", "studies": [{"experiment": "pendulum",
    "agents": [{"agent": "mlqc"}, {"agent": "actor-critic"}],
    "set": {"trial_time": 0.5, "control_cost": 0.05}, "seeds": 5, "trials": 5}]})";
  std::ostringstream out, err;
  ASSERT_EQ(cli::Main({"run-sweep", sweep, "--db", db, "--quiet"}, out, err), kExitOk) << err.str();
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  data->optimum_nodes = 0;
  ReportSummary summary;
  const std::string html = RenderReport(*data, &summary);
  const size_t start = html.find("<section id=\"seeds\">");
  ASSERT_NE(start, std::string::npos);
  const std::string section = html.substr(start, html.find("</section>", start) - start);
  // The final window of 5 trials is trial 5: a run's final = its average reward there.
  std::vector<double> mlqc, ac;
  for (int seed = 1; seed <= 5; ++seed) {
    for (const char* agent : {"mlqc", "actor-critic"}) {
      const double v = SqlDouble(db, absl::StrCat("SELECT t.reward FROM trials t JOIN runs r "
                                                  "USING(run_id) WHERE t.trial = 5 AND r.seed = ",
                                                  seed, " AND r.agent = '", agent, "'"));
      (std::string(agent) == "mlqc" ? mlqc : ac).push_back(v);
    }
  }
  const Interval mi = BootstrapIqmInterval(mlqc, 0.95, 2000, 20020601);
  const Interval ai = BootstrapIqmInterval(ac, 0.95, 2000, 20020601);
  const Improvement poi = ProbabilityOfImprovement(mlqc, ac, 0.95, 2000, 20020601);
  const std::string row = absl::StrCat(
      "<td>5, 5</td><td>", Num(InterquartileMean(mlqc), 3), " ", IntervalText(mi.lo, mi.hi, 3),
      "</td><td>", Num(InterquartileMean(ac), 3), " ", IntervalText(ai.lo, ai.hi, 3), "</td><td>",
      Num(poi.p, 2), " ", IntervalText(poi.ci.lo, poi.ci.hi, 2), "</td><td>",
      Num(SmallestDetectableEffect(5, 5), 2), "</td>");
  EXPECT_NE(section.find(row), std::string::npos) << row << "\n" << section;
  EXPECT_NE(section.find("2.02"), std::string::npos);  // d at 5 seeds per arm (STATS.md)
  // A profile of the task's two groups, and the learned-by-k chart.
  EXPECT_NE(section.find("Performance profile: pendulum [figure-seeds]"), std::string::npos);
  EXPECT_NE(section.find("Seeds learned by trial k: pendulum [figure-seeds]"), std::string::npos);
}

}  // namespace
}  // namespace mmrl::dashboard
