// The report's "Claims of your sweeps" (dashboard/sections/sweep_claims.cc):
// a user sweep with two claims, one clear and one that stays undecided at the
// seeds given, run through `mmrl run-sweep`, gets a row per claim with the
// right verdicts; a store whose sweeps state no claims gets no section.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "tests/client/cli_harness.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;

// Flat Q and MMRL(2), MMRL(4), 10 seeds: MMRL(4) at <= 30 final mean steps
// in at least half of the seeds (every seed: held at 10 seeds), and MMRL(2)
// better than MMRL(4) (a coin at 10 seeds: undecided).
constexpr char kSweep[] = R"({"name": "mine", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"},
               {"agent": "mmrl", "grid": [{"key": "modules", "values": [2, 4]}]}],
    "seeds": 10, "trials": 400}],
  "claims": [
    {"name": "mmrl4-mostly-under-30", "source": "my assumption",
     "statistic": {"kind": "SUCCESS", "success_steps": 30},
     "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "AT_LEAST",
     "threshold": 0.5},
    {"name": "two-modules-beat-four", "source": "my hunch",
     "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
     "arm_b": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "BETTER"}]})";

class SweepClaimsSectionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("sweep_claims_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Store(const std::string& sweep_json) {
    const std::string file = (dir_ / "sweep.json").string(), db = (dir_ / "r.db").string();
    std::ofstream(file) << sweep_json;
    const auto r = cli::test_support::Cli({"run-sweep", file, "--db", db, "--quiet"});
    EXPECT_EQ(r.code, kExitOk) << r.err;
    return db;
  }
  // The HTML of the section, or "" if the page has none.
  static std::string Section(const std::string& html) {
    const size_t at = html.find("<section id=\"sweep-claims\">");
    if (at == std::string::npos) return "";
    return html.substr(at, html.find("</section>", at) - at);
  }
  // The table row that names `claim`.
  static std::string Row(const std::string& section, const std::string& claim) {
    const size_t at = section.find("<td>" + claim + "</td>");
    if (at == std::string::npos) return "";
    const size_t begin = section.rfind("<tr>", at);
    return section.substr(begin, section.find("</tr>", at) - begin);
  }
  fs::path dir_;
};

TEST_F(SweepClaimsSectionTest, UserSweepGetsARowPerClaimWithItsVerdict) {
  absl::StatusOr<ReportData> data = LoadReportData(Store(kSweep), std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->sweep_claims.size(), 1u);
  const std::string section = Section(RenderReport(*data));
  ASSERT_FALSE(section.empty());
  EXPECT_NE(section.find("Claims of your sweeps"), std::string::npos);
  EXPECT_NE(section.find("Waudby-Smith &amp; Ramdas 2024"), std::string::npos);  // cited
  EXPECT_NE(section.find("Robbins 1970"), std::string::npos);
  EXPECT_NE(section.find("Holm 1979"), std::string::npos);

  const std::string clear = Row(section, "mmrl4-mostly-under-30");
  ASSERT_FALSE(clear.empty()) << section;
  EXPECT_NE(clear.find("class=\"held\">held<"), std::string::npos) << clear;
  EXPECT_NE(clear.find("<td>10</td>"), std::string::npos) << clear;  // seeds used
  EXPECT_NE(clear.find("success: final mean steps &lt;= 30"), std::string::npos) << clear;
  EXPECT_NE(clear.find("agent=mmrl modules=4"), std::string::npos) << clear;
  EXPECT_NE(clear.find("my assumption"), std::string::npos) << clear;

  const std::string close = Row(section, "two-modules-beat-four");
  ASSERT_FALSE(close.empty()) << section;
  EXPECT_NE(close.find("undecided at 10 seeds"), std::string::npos) << close;
  EXPECT_EQ(close.find(">held<"), std::string::npos) << close;
  EXPECT_NE(close.find("A: agent=mmrl modules=2 vs B: agent=mmrl modules=4"), std::string::npos);
  EXPECT_NE(close.find("my hunch"), std::string::npos) << close;
}

TEST_F(SweepClaimsSectionTest, SweepsWithoutClaimsGetNoSection) {
  absl::StatusOr<ReportData> data = LoadReportData(Store(R"({"name": "plain", "studies": [{
      "experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 20}]})"),
                                                   std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_TRUE(data->sweep_claims.empty());
  EXPECT_EQ(Section(RenderReport(*data)), "");
}

}  // namespace
}  // namespace mmrl::dashboard
