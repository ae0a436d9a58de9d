// Which runs the report groups, calls default and compares, on stores written
// by real runs (`mmrl run`, `mmrl run-sweep`) and by the synthetic writer:
// the four wrong outputs of the architecture issue, each pinned.
//   1. hunting trials to criterion in a store that has the pendulum columns;
//   2. "default configuration" from the stored resolved configuration, not the
//      run key; `mmrl run` keys carry their --set overrides;
//   3. MMRL against a baseline only on the same environment, paired by seed;
//   4. CQ-L "not significantly better" than flat Q decided by the rank test.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bench/synthetic_store.h"
#include "dashboard/analysis.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"
#include "dashboard/sections/fig2.h"
#include "runner/config.h"
#include "runner/config_diff.h"
#include "runner/sweep.h"
#include "tests/client/cli_harness.h"
#include "tests/dashboard/report_test_util.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;
using cli::test_support::Cli;
using testing::Claim;
using testing::Sql;
using testing::SqlDouble;

class ReportGroupsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::path(::testing::TempDir()) /
        ("groups_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  // Runs a sweep given as JSON text into `db` in-process.
  void RunSweep(const std::string& json, const std::string& db) {
    const std::string file = Path("sweep.json");
    std::ofstream(file) << json;
    const auto r = Cli({"run-sweep", file, "--db", db, "--threads", "2", "--quiet"});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static ReportData Load(const std::string& db) {
    absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
    EXPECT_TRUE(data.ok()) << data.status();
    return data.ok() ? *std::move(data) : ReportData{};
  }
  static int GroupOf(const ReportData& d, const std::string& agent) {
    for (size_t g = 0; g < d.groups.size(); ++g) {
      if (d.groups[g].agent == agent) return static_cast<int>(g);
    }
    return -1;
  }
  fs::path dir_;
};

// 1. Every store of schema 3+ has trials.upright_time (NULL for hunting runs);
// a hunting run's criterion is still the first 200-trial epoch with mean
// steps <= 10.
TEST_F(ReportGroupsTest, HuntingTrialsToCriterionInAStoreWithPendulumColumns) {
  bench::SyntheticOptions o;
  o.sweep_name = "figure2";
  o.runs = 30;
  o.trials = 1000;
  o.pendulum_runs = 4;  // and some pendulum runs: both criteria in one store
  const std::string db = Path("s.db");
  ASSERT_TRUE(bench::WriteSyntheticStore(db, o).ok());
  const ReportData d = Load(db);
  ASSERT_TRUE(d.has_t_up);
  int hunting = 0;
  for (size_t i = 0; i < d.runs.size(); ++i) {
    if (d.runs[i].experiment != "hunting") continue;
    ++hunting;
    const std::string id = std::to_string(d.runs[i].run_id);
    const double epoch = SqlDouble(
        db,
        "SELECT coalesce(min(e), -1) FROM (SELECT (trial - 1) / 200 AS e, avg(steps) AS m, "
        "count(*) AS c FROM trials WHERE run_id = " +
            id + " GROUP BY e) WHERE m <= 10 AND c = 200");
    const double L = d.aggregates[i].trials_to_criterion;
    if (epoch < 0) {
      EXPECT_TRUE(std::isinf(L)) << d.runs[i].run_key;
    } else {
      EXPECT_EQ(L, 200 * (epoch + 1)) << d.runs[i].run_key;
    }
    EXPECT_EQ(d.aggregates[i].successes_t_up, -1) << "a hunting run has no t_up successes";
  }
  EXPECT_EQ(hunting, 30);
  // The synthetic MMRL curve (floor ~4.3) reaches the criterion in every seed.
  const std::vector<GroupStats> stats = ComputeGroupStats(d);
  const GroupStats& mmrl = stats[GroupOf(d, "mmrl")];
  ASSERT_TRUE(mmrl.has_criterion);
  EXPECT_EQ(mmrl.criterion_reached, 10);
  EXPECT_TRUE(std::isfinite(mmrl.criterion.median));
}

// 2a. A standalone run with an override is not the default configuration,
// whatever its key; a sweep that spells out the default values is.
TEST_F(ReportGroupsTest, DefaultIsTheResolvedConfigurationNotTheRunKey) {
  const std::string db = Path("d.db");
  for (const char* agent : {"flat-q", "cql", "mmrl"}) {
    const auto r =
        Cli({"run", "--experiment", "hunting", "--agent", agent, "--seed", "1", "--trials", "20",
             "--db", db, "--set", "catch_rule=hunter_first", "--quiet"});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  ReportData d = Load(db);
  ASSERT_EQ(d.groups.size(), 3u);
  for (const Group& g : d.groups) {
    EXPECT_FALSE(g.is_default) << g.label;
    EXPECT_NE(g.label.find("catch_rule=hunter_first"), std::string::npos) << g.label;
    EXPECT_EQ(g.env_diff.size(), 1u);
  }
  Figure2Groups f2 = PickFigure2Groups(d);
  EXPECT_EQ(f2.flat_q, -1);
  EXPECT_EQ(f2.cql, -1);
  EXPECT_EQ(f2.mmrl, -1);
  EXPECT_EQ(Claim(ComputeSectionRows(d, ComputeGroupStats(d)), "close to the minimal")->verdict,
            Verdict::kNotRun);

  // A store written by an older build, whose `mmrl run` keys had no
  // parameters: still not the default, and the label says what differs.
  Sql(db, "UPDATE runs SET run_key = experiment || '/' || agent || '/seed=' || seed");
  d = Load(db);
  for (const Group& g : d.groups) {
    EXPECT_FALSE(g.is_default);
    EXPECT_NE(g.label.find("catch_rule=hunter_first"), std::string::npos) << g.label;
  }
  EXPECT_EQ(PickFigure2Groups(d).mmrl, -1);

  // A sweep that sets the defaults explicitly (keys with parameters) is the
  // default configuration and is what Figure 2 draws.
  const std::string db2 = Path("explicit.db");
  RunSweep(R"({"name": "explicit", "studies": [{"experiment": "hunting",
      "set": {"catch_rule": "simultaneous", "max_steps": 100},
      "agents": [{"agent": "flat-q", "set": {"eta": 0.1}}, {"agent": "cql"}, {"agent": "mmrl"}],
      "seeds": 2, "trials": 20}]})",
           db2);
  d = Load(db2);
  for (const Group& g : d.groups) {
    EXPECT_TRUE(g.is_default) << g.label;
    EXPECT_FALSE(g.params.empty()) << "keys name the parameters set";
  }
  f2 = PickFigure2Groups(d);
  EXPECT_GE(f2.flat_q, 0);
  EXPECT_GE(f2.cql, 0);
  EXPECT_GE(f2.mmrl, 0);
}

// 2b. `mmrl run` keys name their overrides, in the sweep's format.
TEST_F(ReportGroupsTest, StandaloneRunKeysCarryTheirOverrides) {
  const std::string db = Path("k.db");
  for (const char* eta : {"0.2", "0.3"}) {
    const auto r =
        Cli({"run", "--experiment", "hunting", "--agent", "flat-q", "--seed", "4", "--trials", "5",
             "--db", db, "--set", std::string("eta=") + eta, "--set", "agent.beta=2", "--quiet"});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const ReportData d = Load(db);
  ASSERT_EQ(d.runs.size(), 2u);
  EXPECT_EQ(d.runs[0].run_key, "hunting/flat-q/beta=2/eta=0.20000000000000001/trials=5/seed=4");
  EXPECT_EQ(d.runs[1].run_key, "hunting/flat-q/beta=2/eta=0.29999999999999999/trials=5/seed=4");
  EXPECT_EQ(d.groups.size(), 2u) << "two configurations, two groups";
  // The same key as a sweep gives the same run.
  absl::StatusOr<v1::Sweep> sweep = runner::ParseSweepJson(R"({"name": "k", "studies": [{
      "experiment": "hunting", "agents": [{"agent": "flat-q", "set": {"beta": 2, "eta": 0.2}}],
      "seeds": 1, "first_seed": 4, "trials": 5}]})");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].run_key, d.runs[0].run_key);
}

// 3. MMRL is compared only with baselines on the same environment, and
// paired by seed when they share enough seeds.
TEST_F(ReportGroupsTest, ComparisonsStayWithinOneEnvironmentAndPairBySeed) {
  const std::string db = Path("c.db");
  RunSweep(R"({"name": "variants", "studies": [
      {"experiment": "hunting", "agents": [{"agent": "mmrl"}, {"agent": "flat-q"}],
       "seeds": 6, "trials": 30},
      {"experiment": "hunting", "set": {"catch_rule": "hunter_first"},
       "agents": [{"agent": "cql"}], "seeds": 6, "trials": 30}]})",
           db);
  const ReportData d = Load(db);
  const int mmrl = GroupOf(d, "mmrl"), flat = GroupOf(d, "flat-q"), cql = GroupOf(d, "cql");
  ASSERT_GE(mmrl, 0);
  EXPECT_EQ(d.groups[mmrl].env_key, d.groups[flat].env_key);
  EXPECT_NE(d.groups[mmrl].env_key, d.groups[cql].env_key);
  const std::vector<Comparison> c = ComputeComparisons(d, ComputeGroupStats(d));
  ASSERT_EQ(c.size(), 1u) << "CQ-L on hunter_first is another task";
  EXPECT_EQ(c[0].mmrl_group, mmrl);
  EXPECT_EQ(c[0].baseline_group, flat);
  ASSERT_TRUE(c[0].test.paired);
  EXPECT_EQ(c[0].test.signed_rank.n, 6);
  // The paired test is the signed-rank test of the per-seed differences.
  const std::map<int64_t, double> fm = FinalsBySeed(d, mmrl), ff = FinalsBySeed(d, flat);
  std::vector<double> x, y;
  for (const auto& [seed, v] : fm) {
    x.push_back(v);
    y.push_back(ff.at(seed));
  }
  EXPECT_DOUBLE_EQ(c[0].test.p, WilcoxonSignedRank(x, y).p);
  // The page says which test and which environment.
  const std::string html = RenderReport(d);
  EXPECT_NE(html.find("signed-rank (paired by seed)"), std::string::npos);

  // With fewer than kMinPairs common seeds: unpaired Mann-Whitney over all runs.
  Sql(db, "UPDATE runs SET seed = seed + 100 WHERE agent = 'flat-q' AND seed > 2");
  const ReportData d2 = Load(db);
  const std::vector<Comparison> c2 = ComputeComparisons(d2, ComputeGroupStats(d2));
  ASSERT_EQ(c2.size(), 1u);
  EXPECT_FALSE(c2[0].test.paired);
  EXPECT_EQ(c2[0].test.mann_whitney.n1, 6);
  EXPECT_EQ(c2[0].test.mann_whitney.n2, 6);
}

// 4. SPEC 8 (revised): "not significantly better" is the two-sided rank
// test; the ratio band is a claim of its own ("same order").
TEST_F(ReportGroupsTest, CqlNotSignificantlyBetterIsTheRankTest) {
  bench::SyntheticOptions o;
  o.sweep_name = "figure2";
  o.runs = 30;
  o.trials = 1000;
  const std::string db = Path("f2.db");
  ASSERT_TRUE(bench::WriteSyntheticStore(db, o).ok());
  ReportData d = Load(db);
  std::vector<ClaimResult> claims = ComputeSectionRows(d, ComputeGroupStats(d));
  // Synthetic CQ-L (~14) is far better than flat Q (~21) on all 10 seeds.
  const ClaimResult* rank = Claim(claims, "not significantly better");
  ASSERT_NE(rank, nullptr);
  EXPECT_EQ(rank->verdict, Verdict::kNotHeld) << rank->measured;
  EXPECT_NE(rank->measured.find("signed-rank, 10 seed pairs"), std::string::npos) << rank->measured;
  const ClaimResult* order = Claim(claims, "same order");
  ASSERT_NE(order, nullptr);
  EXPECT_EQ(order->verdict, Verdict::kHeld) << order->measured;

  // CQ-L made indistinguishable from flat Q (the same trials): the rank row
  // holds; CQ-L made 3x slower: the ratio row fails.
  Sql(db,
      "CREATE TEMP TABLE pair AS SELECT c.run_id AS cql, f.run_id AS flat FROM runs c JOIN runs f "
      "ON c.seed = f.seed WHERE c.agent = 'cql' AND f.agent = 'flat-q';"
      "UPDATE trials SET steps = (SELECT t.steps FROM pair JOIN trials t ON t.run_id = pair.flat "
      "WHERE pair.cql = trials.run_id AND t.trial = trials.trial) "
      "WHERE run_id IN (SELECT cql FROM pair)");
  d = Load(db);
  claims = ComputeSectionRows(d, ComputeGroupStats(d));
  EXPECT_EQ(Claim(claims, "not significantly better")->verdict, Verdict::kHeld);
  EXPECT_EQ(Claim(claims, "same order")->verdict, Verdict::kHeld);
  Sql(db,
      "UPDATE trials SET steps = 3 * steps WHERE run_id IN (SELECT run_id FROM runs WHERE agent = "
      "'cql')");
  d = Load(db);
  claims = ComputeSectionRows(d, ComputeGroupStats(d));
  EXPECT_EQ(Claim(claims, "same order")->verdict, Verdict::kNotHeld);
}

// The definition itself: differences from the resolved default, by field.
TEST(ConfigDiffTest, DifferencesFromTheResolvedDefault) {
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec("hunting", "mmrl");
  ASSERT_TRUE(spec.ok());
  spec->set_trials(10);
  spec->set_seed(7);
  absl::StatusOr<runner::ConfigDiff> diff = runner::DifferencesFromDefault(*spec);
  ASSERT_TRUE(diff.ok()) << diff.status();
  EXPECT_TRUE(diff->is_default());
  const std::string default_env = diff->env_key;
  ASSERT_TRUE(runner::ApplyOverride(&*spec, "catch_rule", "hunter_first").ok());
  ASSERT_TRUE(runner::ApplyOverride(&*spec, "eta_f", "0.5").ok());
  diff = runner::DifferencesFromDefault(*spec);
  ASSERT_TRUE(diff.ok());
  EXPECT_FALSE(diff->is_default());
  ASSERT_EQ(diff->env.size(), 1u);
  EXPECT_EQ(diff->env[0], (std::pair<std::string, std::string>{"catch_rule", "hunter_first"}));
  ASSERT_EQ(diff->agent.size(), 1u);
  EXPECT_EQ(diff->agent[0].first, "eta_f");
  EXPECT_NE(diff->env_key, default_env);
  // Another agent on the default task faces the same environment.
  absl::StatusOr<v1::RunSpec> flat = runner::NewRunSpec("hunting", "flat-q");
  ASSERT_TRUE(flat.ok());
  flat->set_trials(3);
  absl::StatusOr<runner::ConfigDiff> flat_diff = runner::DifferencesFromDefault(*flat);
  ASSERT_TRUE(flat_diff.ok());
  EXPECT_EQ(flat_diff->env_key, default_env);
  // A bad value does not resolve.
  ASSERT_TRUE(runner::ApplyOverride(&*flat, "eta", "-1").ok());
  EXPECT_FALSE(runner::DifferencesFromDefault(*flat).ok());
}

}  // namespace
}  // namespace mmrl::dashboard
