// The report's "Claims of your sweeps" (dashboard/sections/sweep_claims.cc,
// dashboard/claims_view.h): a user sweep with two claims, one clear and one
// that stays undecided at the seeds given, run through `mmrl run-sweep`, gets
// a row per claim with the right verdicts, tier and chart of its interval
// over seeds; the summary counts what the rows say, figure by figure; a store
// whose sweeps state no claims gets no section, and a claim with no seed yet
// no chart.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "absl/strings/match.h"
#include "base/exit_codes.h"
#include "dashboard/claims_view.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/stats.h"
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
    fs::remove(db);
    return Add(sweep_json, db);
  }
  // Runs one more sweep into `db`.
  std::string Add(const std::string& sweep_json, const std::string& db) {
    const std::string file = (dir_ / "sweep.json").string();
    std::ofstream(file) << sweep_json;
    const auto r = cli::test_support::Cli({"run-sweep", file, "--db", db, "--quiet"});
    EXPECT_EQ(r.code, kExitOk) << r.err;
    return db;
  }
  // The HTML of the section, or "" if the page has none.
  static size_t Count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  }
  static std::string Section(const std::string& html) {
    const size_t at = html.find("<section id=\"sweep-claims\">");
    if (at == std::string::npos) return "";
    return html.substr(at, html.find("</section>", at) - at);
  }
  // The table row that names `claim`.
  static std::string Row(const std::string& section, const std::string& claim) {
    const size_t at = section.find("<b>" + claim + "</b>");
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
  EXPECT_TRUE(absl::EndsWith(clear, "<td>user</td>")) << clear;      // the tier, last
  EXPECT_EQ(Count(clear, "class=\"chart\""), 1u) << clear;           // its interval over seeds
  EXPECT_NE(clear.find("success: final mean steps &lt;= 30"), std::string::npos) << clear;
  EXPECT_NE(clear.find("agent=mmrl modules=4"), std::string::npos) << clear;
  EXPECT_NE(clear.find("my assumption"), std::string::npos) << clear;

  const std::string close = Row(section, "two-modules-beat-four");
  ASSERT_FALSE(close.empty()) << section;
  EXPECT_NE(close.find("undecided at 10 seeds"), std::string::npos) << close;
  EXPECT_EQ(close.find(">held<"), std::string::npos) << close;
  EXPECT_NE(close.find("A: agent=mmrl modules=2 vs B: agent=mmrl modules=4"), std::string::npos);
  EXPECT_NE(close.find("my hunch"), std::string::npos) << close;
  EXPECT_EQ(Count(close, "class=\"chart\""), 1u) << close;

  // The summary: a user sweep is its own "figure"; the undecided claim is
  // named with the value it still straddles and what its seeds can detect.
  EXPECT_NE(section.find("<b>sweep mine</b>: 1 of 2 claims held, 1 undecided."), std::string::npos)
      << section;
  EXPECT_NE(section.find("<i>two-modules-beat-four</i>"), std::string::npos) << section;
  EXPECT_NE(section.find("which still contains 0.500"), std::string::npos) << section;
  EXPECT_NE(section.find("detects only effects of d &ge; 1.33"), std::string::npos) << section;
  EXPECT_EQ(section.find("<i>mmrl4-mostly-under-30</i>"), std::string::npos);  // held: not listed
}

// Two sweeps of one figure and a user sweep in one store: the summary's
// counts are the rows' verdicts, grouped by figure, the figure first.
TEST_F(SweepClaimsSectionTest, SummaryCountsTheVerdictsFigureByFigure) {
  const std::string db = Store(R"({"name": "mine", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "mmrl", "set": {"modules": 4}}], "seeds": 10, "trials": 400}],
    "claims": [{"name": "user-held", "statistic": {"kind": "SUCCESS", "success_steps": 30},
      "arm_a": {"agent": "mmrl"}, "relation": "AT_LEAST", "threshold": 0.5}]})");
  std::string figure = kSweep;
  figure.replace(figure.find("\"mine\""), 6, "\"figure9\"");
  Add(figure, db);
  // A variant of the figure's sweep: a claim that cannot hold (no run ends
  // with a mean below one step), tier "floor".
  Add(R"({"name": "figure9-b2", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "mmrl", "set": {"modules": 4}}], "seeds": 10, "trials": 400}],
    "claims": [{"name": "never", "tier": "FLOOR",
      "statistic": {"kind": "SUCCESS", "success_steps": 0.5},
      "arm_a": {"agent": "mmrl"}, "relation": "AT_LEAST", "threshold": 0.5}]})",
      db);
  Add(R"({"name": "plain", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 20}]})",
      db);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->sweep_claims.size(), 3u);  // "plain" states none

  const std::vector<FigureTally> figures = TallyByFigure(data->sweep_claims);
  ASSERT_EQ(figures.size(), 2u);
  EXPECT_EQ(figures[0].figure, "Figure 9");  // before the user sweep added first
  EXPECT_EQ(figures[1].figure, "sweep mine");
  // The counts are the verdicts of the claims, counted here by hand.
  for (const FigureTally& f : figures) {
    int held = 0, not_held = 0, undecided = 0;
    for (const claims::ClaimResult* c : f.claims) {
      held += ShownVerdict(*c) == stats::Verdict::kHeld;
      not_held += ShownVerdict(*c) == stats::Verdict::kDidNotHold;
      undecided += ShownVerdict(*c) == stats::Verdict::kUndecided;
    }
    EXPECT_EQ(f.held, held) << f.figure;
    EXPECT_EQ(f.not_held, not_held) << f.figure;
    EXPECT_EQ(f.undecided, undecided) << f.figure;
  }
  EXPECT_EQ(figures[0].claims.size(), 3u);
  EXPECT_EQ(figures[0].held, 1);
  EXPECT_EQ(figures[0].not_held, 1);
  EXPECT_EQ(figures[0].undecided, 1);
  EXPECT_EQ(figures[1].held, 1);

  const std::string section = Section(RenderReport(*data));
  const size_t fig9 = section.find(
      "<b>Figure 9</b>: 1 of 3 claims held, 1 did not hold, 1 "
      "undecided.");
  const size_t mine = section.find("<b>sweep mine</b>: 1 of 1 claim held.");
  ASSERT_NE(fig9, std::string::npos) << section;
  ASSERT_NE(mine, std::string::npos) << section;
  EXPECT_LT(fig9, mine);
  EXPECT_NE(section.find("<i>never</i> (success: final mean steps &lt;= 0.5, agent=mmrl: rate "
                         "&gt;= 0.5) did not hold: its rate is in [0.000, "),
            std::string::npos)
      << section;
  EXPECT_NE(section.find("which lies below 0.500"), std::string::npos) << section;
  const std::string never = Row(section, "never");
  EXPECT_NE(never.find("class=\"notheld\">did not hold<"), std::string::npos) << never;
  EXPECT_TRUE(absl::EndsWith(never, "<td>floor</td>")) << never;
  // One row and one chart per claim; none for the sweep without claims.
  EXPECT_EQ(Count(section, "<tr><td>"), 4u) << section;
  EXPECT_EQ(Count(section, "class=\"chart\""), 4u) << section;
  EXPECT_EQ(section.find("<td>plain</td>"), std::string::npos);
}

// A claim that could not be decided yet (no done run of its arm) gets a row
// without a chart, and the summary says why: nothing crashes on an empty
// history.
TEST_F(SweepClaimsSectionTest, ClaimWithoutSeedsGetsARowWithoutAChart) {
  ReportData data;
  claims::SweepClaims s;
  s.sweep = "figure3";
  claims::ClaimResult c;
  c.claim.set_name("waiting");
  c.status =
      absl::FailedPreconditionError("claims[0].arm_a: no done run of the sweep selected yet");
  s.claims.push_back(c);
  c.claim.set_name("started");  // decidable, but no seed added
  c.status = absl::OkStatus();
  s.claims.push_back(c);
  data.sweep_claims.push_back(s);
  EXPECT_EQ(HistoryChartSpec(data.sweep_claims[0].claims[0]), "");
  const std::string section = Section(RenderReport(data));
  ASSERT_FALSE(section.empty());
  EXPECT_EQ(Count(section, "class=\"chart\""), 0u) << section;
  EXPECT_EQ(Count(section, "<tr><td>"), 2u) << section;
  EXPECT_NE(section.find("<b>Figure 3</b>: 0 of 2 claims held, 2 undecided."), std::string::npos)
      << section;
  EXPECT_NE(section.find("could not be decided: claims[0].arm_a: no done run"), std::string::npos)
      << section;
  EXPECT_NE(section.find("<i>started</i>"), std::string::npos) << section;
}

// A claim whose sequence emptied (the seeds contradict a constant rate) is
// undecided, and the summary says so instead of asking for more seeds.
TEST_F(SweepClaimsSectionTest, ContradictorySeedsAreSaidSo) {
  ReportData data;
  claims::SweepClaims s;
  s.sweep = "drift";
  claims::ClaimResult c;
  c.claim.set_name("drifting");
  c.stats_claim.threshold = 0.5;
  c.seeds = {1, 2};
  c.history = {{.seed = 1, .seeds = 1, .interval = {0.1, 1}},
               {.seed = 2, .seeds = 2, .interval = {0.4, 0.6}}};
  c.evaluation.seeds = 2;
  c.evaluation.used = 2;
  c.evaluation.interval = {0.4, 0.6};
  c.evaluation.contradictory = true;
  s.claims.push_back(c);
  data.sweep_claims.push_back(s);
  const std::string section = Section(RenderReport(data));
  EXPECT_NE(section.find("<b>sweep drift</b>: 0 of 1 claim held, 1 undecided."), std::string::npos)
      << section;
  EXPECT_NE(section.find("its seeds contradict a constant rate"), std::string::npos) << section;
  EXPECT_EQ(section.find("decided once the interval"), std::string::npos) << section;
  EXPECT_EQ(Count(section, "class=\"chart\""), 1u) << section;
}

TEST(ClaimsViewTest, FigureOfSweepReadsTheSweepsName) {
  EXPECT_EQ(FigureOfSweep("figure2"), "Figure 2");
  EXPECT_EQ(FigureOfSweep("figure4-6"), "Figures 4-6");
  EXPECT_EQ(FigureOfSweep("figure7-b2"), "Figure 7");
  EXPECT_EQ(FigureOfSweep("figure5-exact"), "Figure 5");
  EXPECT_EQ(FigureOfSweep("figure"), "sweep figure");
  EXPECT_EQ(FigureOfSweep("heldout-b2"), "sweep heldout-b2");
  EXPECT_EQ(FigureNumberOfSweep("figure12"), 12);
  EXPECT_EQ(FigureNumberOfSweep("robustness"), -1);
  EXPECT_EQ(TierText(v1::Claim::PAPER_WORDS), "the paper's words");
  EXPECT_EQ(TierText(v1::Claim::TIER_UNSPECIFIED), "user");
}

TEST(ClaimsViewTest, SmallestDetectableEffectFollowsTheArms) {
  claims::ClaimResult c;
  c.seeds = {1};
  EXPECT_TRUE(std::isnan(SmallestDetectableEffectOf(c)));
  c.seeds = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  c.claim.set_relation(v1::Claim::BETTER);  // two-sample, as "across seeds": 1.33 at 10 seeds
  EXPECT_NEAR(SmallestDetectableEffectOf(c), SmallestDetectableEffect(10, 10), 1e-12);
  EXPECT_NEAR(SmallestDetectableEffectOf(c), 1.325, 0.001);
  c.claim.set_relation(v1::Claim::AT_LEAST);  // one-sample: (t_.975,9 + t_.8,9) / sqrt(10)
  EXPECT_NEAR(SmallestDetectableEffectOf(c), (2.262157 + 0.883404) / std::sqrt(10.0), 1e-3);
}

TEST_F(SweepClaimsSectionTest, SweepsWithoutClaimsGetNoSection) {
  absl::StatusOr<ReportData> data = LoadReportData(Store(R"({"name": "plain", "studies": [{
      "experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 20}]})"),
                                                   std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_TRUE(data->sweep_claims.empty());
  EXPECT_EQ(Section(RenderReport(*data)), "");
}

TEST(ClaimsViewTest, HistoryChartDrawsEveryStepAndTheBoundaries) {
  claims::ClaimResult c;
  c.stats_claim = {.relation = stats::Relation::kEquivalent,
                   .method = stats::Method::kMeanDifference,
                   .margin = 2,
                   .lo = -10,
                   .hi = 10};
  c.history = {{.seed = 3, .seeds = 1, .interval = {-9, 8}},
               {.seed = 7, .seeds = 2, .interval = {-1.5, 1.25}, .verdict = stats::Verdict::kHeld}};
  const std::string spec = HistoryChartSpec(c);
  for (const char* want :
       {R"({"seeds":1,"seed":3,"x0":0.5,"x1":1.55,"lo":-9,"hi":8,)"
        R"("verdict":"undecided"})",
        R"({"seeds":2,"seed":7,"x0":1.5,"x1":2.55,"lo":-1.5,"hi":1.25,)"
        R"("verdict":"held"})",
        R"("domain":[0.5,2.5])", R"({"b":-2,)", R"({"b":2,)", R"("title":"mean A - B")"}) {
    EXPECT_NE(spec.find(want), std::string::npos) << want << "\n" << spec;
  }
}

}  // namespace
}  // namespace mmrl::dashboard
