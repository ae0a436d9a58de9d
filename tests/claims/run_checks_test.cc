// The figure checks a claim may name (claims/run_checks.h) and the claim
// language's scale and NOT_BETTER on a store: each check's values agree, run by
// run, with what the report's sections measure on the same store (the report
// reads the store through dashboard/report_data.h, the claims through
// claims/evaluate.h); and the paper's sweep files plan with their claims.
#include "claims/run_checks.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <set>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "claims/evaluate.h"
#include "dashboard/analysis.h"
#include "dashboard/report_data.h"
#include "dashboard/sections/fig5_6.h"
#include "dashboard/sections/fig7.h"
#include "dashboard/sections/fig8.h"
#include "runner/claim_spec.h"
#include "runner/sweep.h"
#include "tests/client/cli_harness.h"

namespace mmrl::claims {
namespace {

namespace fs = std::filesystem;
using cli::test_support::Cli;
using cli::test_support::Result;

TEST(RunChecksTest, ComputesExactlyTheRegisteredChecks) {
  std::vector<std::string> registered;
  for (const runner::RunCheckInfo& c : runner::RunChecks()) registered.push_back(c.name);
  std::sort(registered.begin(), registered.end());
  EXPECT_EQ(ComputedChecks(), registered);
}

// Every paper sweep states its claims with a source (the paper's words, a
// figure, or an assumption, never a document the user lacks) and a tier, and
// plans.
TEST(PaperClaimsTest, PaperSweepFilesPlanWithTheirClaims) {
  int total = 0;
  for (const char* name :
       {"figure2", "figure3", "figure4-6", "figure5-exact", "figure7", "figure7-b2", "figure8"}) {
    absl::StatusOr<v1::Sweep> sweep =
        runner::ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/" + name + ".json");
    ASSERT_TRUE(sweep.ok()) << name << ": " << sweep.status();
    EXPECT_GT(sweep->claims_size(), 0) << name;
    EXPECT_TRUE(dashboard::IsPaperSweep(sweep->name())) << name;
    for (const v1::Claim& c : sweep->claims()) {
      EXPECT_FALSE(c.source().empty()) << name << "/" << c.name();
      EXPECT_EQ(c.source().find("SPEC 8"), std::string::npos) << name << "/" << c.name();
      EXPECT_NE(c.tier(), v1::Claim::TIER_UNSPECIFIED) << name << "/" << c.name();
    }
    total += sweep->claims_size();
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
    EXPECT_TRUE(runs.ok()) << name << ": " << runs.status();
  }
  EXPECT_GE(total, 32);  // every row of the scorecard the sections measured by hand
}

class RunChecksStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("run_checks_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  // Runs `sweep_json` into a fresh store; its claims decided, and the report's data.
  void Run(const std::string& sweep_json) {
    db_ = Path("s.db");
    const std::string file = Path("sweep.json");
    std::ofstream(file) << sweep_json;
    const Result r = Cli({"run-sweep", file, "--db", db_, "--threads", "2", "--quiet"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
    absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db_);
    ASSERT_TRUE(reader.ok()) << reader.status();
    absl::StatusOr<std::vector<SweepClaims>> all = EvaluateStoreClaims(**reader, std::nullopt);
    ASSERT_TRUE(all.ok()) << all.status();
    ASSERT_EQ(all->size(), 1u);
    claims_ = (*all)[0];
    absl::StatusOr<dashboard::ReportData> data = dashboard::LoadReportData(db_, std::nullopt);
    ASSERT_TRUE(data.ok()) << data.status();
    data_ = *std::move(data);
  }
  const ClaimResult& Claim(const std::string& name) const {
    for (const ClaimResult& c : claims_.claims) {
      if (c.claim.name() == name) return c;
    }
    ADD_FAILURE() << "no claim " << name;
    return claims_.claims.front();
  }
  // The report's group of `agent` (with `modules` if > 0).
  int Group(const std::string& agent, int modules = 0) const {
    for (size_t g = 0; g < data_.groups.size(); ++g) {
      const dashboard::Group& group = data_.groups[g];
      if (group.agent != agent || group.runs.empty()) continue;
      if (modules > 0 && data_.runs[group.runs.front()].modules != modules) continue;
      return static_cast<int>(g);
    }
    return -1;
  }
  static double Sum(const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0);
  }

  fs::path dir_;
  std::string db_;
  SweepClaims claims_;
  dashboard::ReportData data_;
};

TEST_F(RunChecksStoreTest, HuntingChecksAndTheScaleAgreeWithTheReport) {
  Run(R"({"name": "h", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 4, "trials": 600}],
    "claims": [
      {"name": "spec", "statistic": {"kind": "CHECK", "check": "hunting-specialised"},
       "arm_a": {"agent": "mmrl"}, "relation": "AT_LEAST", "threshold": 0.5},
      {"name": "spec-flat", "statistic": {"kind": "CHECK", "check": "hunting-specialised"},
       "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST", "threshold": 0.5},
      {"name": "value", "statistic": {"kind": "CHECK", "check": "fig3-value"},
       "arm_a": {"agent": "mmrl"}, "relation": "AT_LEAST", "threshold": 0.5},
      {"name": "far", "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "mmrl"},
       "arm_b": {"agent": "flat-q"}, "relation": "BETTER", "a_scale": 2},
      {"name": "not-better", "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "flat-q"},
       "arm_b": {"agent": "mmrl"}, "relation": "NOT_BETTER"}]})");
  // Specialisation: the report's one-to-one reading, run by run.
  const ClaimResult& spec = Claim("spec");
  ASSERT_TRUE(spec.status.ok()) << spec.status;
  const int mmrl = Group("mmrl"), flat = Group("flat-q");
  ASSERT_GE(mmrl, 0);
  ASSERT_GE(flat, 0);
  ASSERT_EQ(spec.a_values.size(), data_.groups[mmrl].runs.size());
  for (size_t i = 0; i < spec.a_values.size(); ++i) {
    const int r = data_.groups[mmrl].runs[i];
    ASSERT_TRUE(data_.aggregates[r].specialisation.has_value());
    EXPECT_EQ(spec.a_values[i], data_.aggregates[r].specialisation->one_to_one ? 1.0 : 0.0);
    EXPECT_EQ(spec.seeds[i], data_.runs[r].seed);
  }
  // Nothing to check on a non-modular agent: every run left out, undecided.
  const ClaimResult& none = Claim("spec-flat");
  ASSERT_TRUE(none.status.ok()) << none.status;
  EXPECT_EQ(none.evaluation.seeds, 0);
  EXPECT_EQ(none.missing, 4);
  EXPECT_EQ(none.family_verdict, stats::Verdict::kUndecided);
  // A share of modules in [0, 1], on every MMRL run (its last snapshot).
  const ClaimResult& value = Claim("value");
  ASSERT_TRUE(value.status.ok()) << value.status;
  EXPECT_EQ(value.a_values.size(), 4u);
  for (double v : value.a_values) EXPECT_TRUE(v >= 0 && v <= 1 && std::fmod(4 * v, 1) == 0) << v;
  // The scale multiplies arm A's final value, seed by seed; and the claim's
  // verdict is the one of the scaled pairs.
  const ClaimResult& far = Claim("far");
  ASSERT_TRUE(far.status.ok()) << far.status;
  ASSERT_EQ(far.a_values.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    const int ra = data_.groups[mmrl].runs[i], rb = data_.groups[flat].runs[i];
    EXPECT_NEAR(far.a_values[i], 2 * dashboard::FinalValue(data_.runs[ra], data_.aggregates[ra]),
                1e-9);
    EXPECT_NEAR(far.b_values[i], dashboard::FinalValue(data_.runs[rb], data_.aggregates[rb]), 1e-9);
  }
  absl::StatusOr<stats::Evaluation> direct =
      stats::EvaluateClaim(far.stats_claim, far.a_values, far.b_values);
  ASSERT_TRUE(direct.ok());
  EXPECT_EQ(direct->p_held, far.evaluation.p_held);
  // NOT_BETTER of flat Q against MMRL: the complement of MMRL better (ties
  // none: final means of different agents).
  const ClaimResult& nb = Claim("not-better");
  ASSERT_TRUE(nb.status.ok()) << nb.status;
  EXPECT_EQ(nb.stats_claim.relation, stats::Relation::kNotBetter);
  EXPECT_NE(nb.family_verdict, stats::Verdict::kDidNotHold);  // flat Q is not better here
}

TEST_F(RunChecksStoreTest, Figure8ChecksAgreeWithTheReportsSplit) {
  Run(R"({"name": "f8", "studies": [{"experiment": "pendulum", "agents": [{"agent": "mlqc"}],
      "set": {"modules": 4, "trial_time": 40, "switch_trial": 50, "learn_b": true,
              "torque_noise": 1.0, "torque_scale": 0.2, "sigma0": 10, "anneal_eta": 0.1,
              "dyn_rule": "RLS_FORGET", "forget_time": 10},
      "seeds": 3, "trials": 70}],
    "claims": [
      {"name": "both", "statistic": {"kind": "CHECK", "check": "fig8-both-sides"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.9},
      {"name": "two", "statistic": {"kind": "CHECK", "check": "fig8-two-two"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.4},
      {"name": "b", "statistic": {"kind": "CHECK", "check": "fig8-b-not-collapsed"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.9},
      {"name": "cover", "statistic": {"kind": "CHECK", "check": "fig8-cover"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.8},
      {"name": "early", "statistic": {"kind": "CHECK", "check": "fig8-short-reward-early",
       "lo": -3, "hi": 1}, "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.2},
      {"name": "late", "statistic": {"kind": "CHECK", "check": "fig8-short-reward-late",
       "lo": -3, "hi": 1}, "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.2},
      {"name": "long", "statistic": {"kind": "CHECK", "check": "fig8-long-upright-late"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.5}]})");
  const int g = dashboard::PickFigure8Group(data_);
  ASSERT_GE(g, 0);
  const dashboard::Figure8Split split = dashboard::MeasureFigure8(data_, g);
  for (const ClaimResult& c : claims_.claims) ASSERT_TRUE(c.status.ok()) << c.status;
  ASSERT_EQ(split.n, 3);
  EXPECT_EQ(Claim("both").a_values.size(), 3u);
  EXPECT_EQ(Sum(Claim("both").a_values), split.both_sides);
  EXPECT_EQ(Sum(Claim("two").a_values), split.two_two);
  EXPECT_EQ(static_cast<int>(Claim("b").a_values.size()), split.b_n);
  EXPECT_EQ(Sum(Claim("b").a_values), split.b_ok);
  EXPECT_EQ(static_cast<int>(Claim("cover").a_values.size()), split.cover_n);
  EXPECT_EQ(Sum(Claim("cover").a_values), split.covered);
  EXPECT_NEAR(Sum(Claim("early").a_values) / 3, split.reward.mean, 1e-9);
  EXPECT_NEAR(Sum(Claim("late").a_values) / 3, split.short_reward_late.mean, 1e-9);
  EXPECT_NEAR(Sum(Claim("long").a_values) / 3, split.long_success_late.mean, 1e-9);
}

TEST_F(RunChecksStoreTest, Figure5And7ChecksAgreeWithTheReport) {
  Run(R"({"name": "f5", "studies": [{"experiment": "pendulum",
      "agents": [{"agent": "mlqc", "set": {"modules": 2}}], "seeds": 4, "trials": 100,
      "snapshot_trials": [1, 100]}],
    "claims": [
      {"name": "band", "statistic": {"kind": "CHECK", "check": "fig5-band"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.9},
      {"name": "band-any", "statistic": {"kind": "CHECK", "check": "fig5-band-any"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.6},
      {"name": "by40", "statistic": {"kind": "CHECK", "check": "fig7-learned-by-40"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.5},
      {"name": "retention", "statistic": {"kind": "CHECK", "check": "fig7-retention"},
       "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.5}]})");
  for (const ClaimResult& c : claims_.claims) ASSERT_TRUE(c.status.ok()) << c.status;
  const int g = Group("mlqc", 2);
  ASSERT_GE(g, 0);
  const dashboard::Figure56Check f5 = dashboard::CheckFigure56(data_, g);
  EXPECT_EQ(static_cast<int>(Claim("band").a_values.size()), f5.learned);
  EXPECT_EQ(Sum(Claim("band").a_values), f5.learned_ok);
  EXPECT_EQ(Claim("band-any").a_values.size(), f5.seeds.size());
  EXPECT_EQ(Sum(Claim("band-any").a_values), f5.all_ok);
  const dashboard::LearningSummary ls = dashboard::SummariseLearning(data_, g, 100);
  EXPECT_EQ(static_cast<int>(Claim("by40").a_values.size()), ls.learned);
  int by40 = 0;
  for (double L : ls.per_seed) by40 += L <= 40 ? 1 : 0;
  EXPECT_EQ(Sum(Claim("by40").a_values), by40);
  EXPECT_EQ(Claim("retention").a_values, ls.retention_per_seed);
}

TEST_F(RunChecksStoreTest, ScorecardComesFromThePaperSweepsClaimsOnly) {
  // A user's sweep with claims: no scorecard row (its claims are under
  // "Claims of your sweeps"), and the report renders.
  Run(R"({"name": "user", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 2, "trials": 50}],
    "claims": [{"name": "c", "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "mmrl"},
      "arm_b": {"agent": "flat-q"}, "relation": "BETTER"}]})");
  const std::vector<dashboard::GroupStats> stats = dashboard::ComputeGroupStats(data_);
  EXPECT_TRUE(dashboard::ComputeScorecard(data_, stats).empty());
  EXPECT_FALSE(dashboard::ComputeSectionRows(data_, stats).empty());
  // The same runs under a paper sweep's name: one row per claim, its verdict
  // the claim's family verdict, the section's measured text beside it.
  data_.sweep_claims[0].sweep = "figure2";
  data_.sweep_claims[0].claims[0].claim.set_name("flatq-far-from-mmrl");
  const std::vector<dashboard::ClaimResult> rows = dashboard::ComputeScorecard(data_, stats);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].key, "figure2/flatq-far-from-mmrl");
  EXPECT_EQ(rows[0].verdict, dashboard::ScorecardVerdict(data_.sweep_claims[0].claims[0]));
  EXPECT_EQ(rows[0].verdict, dashboard::Verdict::kUndecided);  // 2 seeds decide nothing
  EXPECT_EQ(rows[0].seeds, 2);
  EXPECT_NE(rows[0].measured.find("ratio"), std::string::npos) << rows[0].measured;
}

}  // namespace
}  // namespace mmrl::claims
