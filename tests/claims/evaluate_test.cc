// Claims decided from a results store (claims/evaluate.h) and `mmrl claims`:
// the per-run statistics, a user sweep run through `mmrl run-sweep` and its
// verdicts, the CLI's output and exit codes, and that a sweep with a claim
// that cannot be decided is refused before anything is written.
#include "claims/evaluate.h"

#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "dashboard/analysis.h"
#include "dashboard/report_data.h"
#include "runner/claim_spec.h"
#include "runner/config.h"
#include "runner/sweep.h"
#include "tests/client/cli_harness.h"

namespace mmrl::claims {
namespace {

namespace fs = std::filesystem;
using cli::test_support::Cli;
using cli::test_support::Result;

constexpr double kInf = std::numeric_limits<double>::infinity();

v1::Statistic Stat(const std::string& json) {
  absl::StatusOr<v1::Sweep> sweep =
      runner::ParseSweepJson(R"({"claims": [{"statistic": )" + json + "}]}");
  EXPECT_TRUE(sweep.ok()) << sweep.status();
  return sweep->claims(0).statistic();
}

TEST(ClaimStatisticTest, ConstantsAgreeWithTheReport) {
  EXPECT_EQ(kHuntingEpoch, dashboard::kHuntingEpoch);
  EXPECT_EQ(kHuntingCriterionSteps, dashboard::kHuntingCriterionSteps);
  EXPECT_EQ(runner::kDefaultSuccessSteps, dashboard::kHuntingSuccessSteps);
  EXPECT_EQ(runner::kDefaultLearnedWithin, dashboard::kLearnedWithinTrials);
}

TEST(ClaimStatisticTest, FinalIsTheMeanOfTheLastFifth) {
  RunTrials hunting{"hunting", {}, {}, {}, {}};
  for (int t = 1; t <= 10; ++t) hunting.steps.push_back(t);  // last fifth: trials 9, 10
  hunting.reward.assign(10, 0);
  EXPECT_DOUBLE_EQ(RunStatistic(Stat(R"({"kind": "FINAL"})"), hunting), 9.5);
  RunTrials pendulum{"pendulum", std::vector<double>(10, 1), {}, {}, {}};
  pendulum.reward = {0, 0, 0, 0, 0, 0, 0, 0, 4, std::nan("")};  // a NULL reward is skipped
  EXPECT_DOUBLE_EQ(RunStatistic(Stat(R"({"kind": "FINAL"})"), pendulum), 4);
  // Success (hunting): final mean steps <= success_steps.
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "SUCCESS", "success_steps": 9.5})"), hunting), 1);
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "SUCCESS", "success_steps": 9})"), hunting), 0);
  // A window of a stored metric.
  EXPECT_DOUBLE_EQ(RunStatistic(Stat(R"({"kind": "TRIAL_METRIC", "metric": "steps",
      "first_trial": 2, "last_trial": 4})"),
                                hunting),
                   3);
  hunting.metrics["sigma"] = std::vector<double>(10, 0.25);
  EXPECT_DOUBLE_EQ(RunStatistic(Stat(R"({"kind": "TRIAL_METRIC", "metric": "sigma"})"), hunting),
                   0.25);
  EXPECT_TRUE(
      std::isnan(RunStatistic(Stat(R"({"kind": "TRIAL_METRIC", "metric": "b"})"), hunting)));
}

TEST(ClaimStatisticTest, ModuleMetricReducesTheModulesPerTrialThenAveragesTheWindow) {
  RunTrials run{"hunting", std::vector<double>(5, 10), std::vector<double>(5, 0), {}, {}};
  const double nan = std::nan("");
  // 5 trials of 3 modules; module 2 is NULL in trial 5.
  run.module_metrics["responsibility"] = {
      {0.2, 0.3, 0.5}, {0.1, 0.1, 0.8}, {0.6, 0.2, 0.2}, {0.3, 0.3, 0.4}, {0.9, 0.1, nan}};
  auto stat = [&](const std::string& extra) {
    return RunStatistic(
        Stat(R"({"kind": "MODULE_METRIC", "metric": "responsibility", "first_trial": 2,
                 "last_trial": 5)" +
             extra + "}"),
        run);
  };
  // Trials 2..5: max 0.8, 0.6, 0.4, 0.9 -> 0.675; min 0.1, 0.2, 0.3, 0.1 -> 0.175;
  // mean (NULL skipped) 1/3, 1/3, 1/3, 0.5 -> 0.375; module 2: 0.8, 0.2, 0.4 (NULL) -> 1.4/3.
  EXPECT_DOUBLE_EQ(stat(R"(, "module_reduce": "MAX")"), 0.675);
  EXPECT_DOUBLE_EQ(stat(R"(, "module_reduce": "MIN")"), 0.175);
  EXPECT_DOUBLE_EQ(stat(""), (1.0 / 3 + 1.0 / 3 + 1.0 / 3 + 0.5) / 4);
  EXPECT_DOUBLE_EQ(stat(R"(, "module": 2)"), 1.4 / 3);
  // A metric the run does not hold: not measurable.
  EXPECT_TRUE(std::isnan(RunStatistic(Stat(R"({"kind": "MODULE_METRIC", "metric": "a21"})"), run)));
}

TEST(ClaimStatisticTest, TrialsToCriterionIsCensoredAtInfinity) {
  // Hunting: the end of the first full 200-trial epoch with mean steps <= 10.
  RunTrials run{"hunting", std::vector<double>(500, 50), std::vector<double>(500, 0), {}, {}};
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "TRIALS_TO_CRITERION"})"), run), kInf);
  for (int t = 200; t < 400; ++t) run.steps[t] = 10;
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "TRIALS_TO_CRITERION"})"), run), 400);
  // Pendulum: SPEC 8's L, 3 consecutive trials upright >= 10 s.
  RunTrials p{"pendulum",
              std::vector<double>(8, 1),
              std::vector<double>(8, 0),
              {0, 12, 0, 11, 12, 13, 0, 0},
              {}};
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "TRIALS_TO_CRITERION"})"), p), 4);
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "SUCCESS", "within_trials": 4})"), p), 1);
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "SUCCESS", "within_trials": 3})"), p), 0);
  p.upright.assign(8, 0);
  EXPECT_EQ(RunStatistic(Stat(R"({"kind": "TRIALS_TO_CRITERION"})"), p), kInf);
}

// A user sweep: flat Q and MMRL with 2 and 4 modules, 10 seeds, with two
// claims: one clear (MMRL(4)'s final mean steps <= 30 in most seeds: every
// seed does), one close (MMRL(2) better than MMRL(4): a coin at 10 seeds).
constexpr char kUserSweep[] = R"({"name": "user", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"},
               {"agent": "mmrl", "grid": [{"key": "modules", "values": [2, 4]}]}],
    "seeds": 10, "trials": 400}],
  "claims": [
    {"name": "mmrl4-mostly-under-30", "source": "assumption: plainly true",
     "statistic": {"kind": "SUCCESS", "success_steps": 30},
     "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "AT_LEAST",
     "threshold": 0.5},
    {"name": "two-modules-beat-four", "source": "a close call",
     "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
     "arm_b": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "BETTER"}]})";

class ClaimsStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::path(::testing::TempDir()) /
        ("claims_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  // Runs `sweep_json` into `db` through `mmrl run-sweep`.
  void RunSweep(const std::string& sweep_json, const std::string& db) {
    const Result r = Cli(
        {"run-sweep", Write("sweep.json", sweep_json), "--db", db, "--threads", "2", "--quiet"});
    ASSERT_EQ(r.code, kExitOk) << r.err;
  }
  fs::path dir_;
};

TEST_F(ClaimsStoreTest, UserSweepGetsOneClearAndOneUndecidedVerdict) {
  const std::string db = Path("u.db");
  RunSweep(kUserSweep, db);
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  ASSERT_TRUE(reader.ok()) << reader.status();
  absl::StatusOr<std::vector<SweepClaims>> all = EvaluateStoreClaims(**reader, std::nullopt);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 1u);
  const SweepClaims& s = (*all)[0];
  EXPECT_EQ(s.sweep, "user");
  EXPECT_DOUBLE_EQ(s.family_alpha, 0.05);
  ASSERT_EQ(s.claims.size(), 2u);

  const ClaimResult& clear = s.claims[0];
  ASSERT_TRUE(clear.status.ok()) << clear.status;
  EXPECT_EQ(clear.stats_claim.method, stats::Method::kRate);
  EXPECT_EQ(clear.seeds, (std::vector<int64_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  EXPECT_EQ(clear.evaluation.seeds, 10);
  EXPECT_EQ(clear.own_verdict, stats::Verdict::kHeld);
  EXPECT_EQ(clear.family_verdict, stats::Verdict::kHeld);
  EXPECT_GT(clear.evaluation.interval.lo, 0.5);  // the rate's CS lies above p0
  EXPECT_LE(clear.evaluation.p_held, 0.05 / 2);  // Holm's first step with two claims

  const ClaimResult& close = s.claims[1];
  ASSERT_TRUE(close.status.ok()) << close.status;
  EXPECT_EQ(close.stats_claim.method, stats::Method::kSign);
  EXPECT_EQ(close.seeds.size(), 10u);  // paired by seed
  EXPECT_EQ(close.family_verdict, stats::Verdict::kUndecided);
  EXPECT_LT(close.evaluation.interval.lo, 0.5);  // q's CS straddles 1/2
  EXPECT_GT(close.evaluation.interval.hi, 0.5);
  EXPECT_EQ(VerdictText(close.family_verdict, close.evaluation.seeds), "undecided at 10 seeds");
}

// A DecisionCache and a reader kept over several decisions, while the sweep
// grows between them (3 seeds, then 10), decide as a fresh reader and no cache
// do: the same verdicts, intervals and seeds. Each run's configuration is
// parsed, and each of its statistics computed, once however often the sweep
// is decided.
TEST_F(ClaimsStoreTest, DecisionCacheKeptOverDecisionsDecidesAlike) {
  const std::string db = Path("cached.db");
  std::string three = kUserSweep;
  three.replace(three.find("\"seeds\": 10"), 11, "\"seeds\": 3");
  RunSweep(three, db);
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> kept_reader =
      store::ResultsReader::Open(db);
  ASSERT_TRUE(kept_reader.ok());
  DecisionCache cache;
  size_t values_at_three = 0;
  for (const std::string& sweep : {three, std::string(kUserSweep), std::string(kUserSweep)}) {
    if (sweep != three) RunSweep(sweep, db);  // grows it to 10 seeds (then resumes: nothing)
    absl::StatusOr<std::unique_ptr<store::ResultsReader>> fresh_reader =
        store::ResultsReader::Open(db);
    ASSERT_TRUE(fresh_reader.ok());
    absl::StatusOr<std::optional<SweepClaims>> fresh = EvaluateSweepClaims(**fresh_reader, "user");
    ASSERT_TRUE(fresh.ok() && fresh->has_value()) << fresh.status();
    absl::StatusOr<std::optional<SweepClaims>> kept =
        EvaluateSweepClaims(**kept_reader, "user", &cache);
    ASSERT_TRUE(kept.ok() && kept->has_value()) << kept.status();
    ASSERT_EQ((*kept)->claims.size(), (*fresh)->claims.size());
    for (size_t i = 0; i < (*kept)->claims.size(); ++i) {
      const ClaimResult& a = (*fresh)->claims[i];
      const ClaimResult& b = (*kept)->claims[i];
      EXPECT_EQ(a.family_verdict, b.family_verdict) << a.claim.name();
      EXPECT_EQ(a.seeds, b.seeds) << a.claim.name();
      EXPECT_EQ(a.a_values, b.a_values) << a.claim.name();
      EXPECT_EQ(a.b_values, b.b_values) << a.claim.name();
      EXPECT_EQ(a.evaluation.interval.lo, b.evaluation.interval.lo) << a.claim.name();
      EXPECT_EQ(a.evaluation.interval.hi, b.evaluation.interval.hi) << a.claim.name();
    }
    EXPECT_EQ((*kept)->claims[0].seeds.size(), sweep == three ? 3u : 10u);
    absl::StatusOr<std::vector<store::DoneRunRow>> done = (*fresh_reader)->DoneRuns("user");
    ASSERT_TRUE(done.ok());
    EXPECT_EQ(cache.configs(), done->size());  // one parse per run, not per decision
    if (sweep == three) {
      values_at_three = cache.values();
      EXPECT_GT(values_at_three, 0u);
    } else {
      // The 3 seeds' values were kept and the 7 new seeds' added: 10/3 as many.
      EXPECT_EQ(cache.values() * 3, values_at_three * 10);
    }
  }
  // A configuration that does not parse is kept as its error.
  EXPECT_FALSE(cache.Parse("{not json").ok());
  EXPECT_FALSE(cache.Parse("{not json").ok());
}

// A primed configuration is what Parse then gives, unparsed (run-sweep primes
// the specs it planned); priming a JSON already held changes nothing.
TEST(DecisionCacheTest, APrimedSpecIsWhatParseGivesAndDoesNotReplaceOneHeld) {
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec("hunting", "mmrl");
  ASSERT_TRUE(spec.ok()) << spec.status();
  spec->set_seed(7);
  const std::string json = runner::ToJson(*spec);
  DecisionCache cache;
  v1::RunSpec primed = *spec;
  primed.set_seed(8);  // not what the JSON says: shows that Parse did not parse it
  cache.Prime(json, primed);
  ASSERT_TRUE(cache.Parse(json).ok());
  EXPECT_EQ(cache.Parse(json)->seed(), 8u);
  EXPECT_EQ(cache.configs(), 1u);
  cache.Prime(json, *spec);  // held already: kept as it was
  EXPECT_EQ(cache.Parse(json)->seed(), 8u);
  // A JSON parsed first is kept too.
  DecisionCache parsed;
  ASSERT_TRUE(parsed.Parse(json).ok());
  parsed.Prime(json, primed);
  EXPECT_EQ(parsed.Parse(json)->seed(), 7u);
}

TEST_F(ClaimsStoreTest, FewerSeedsDoneFewerSeedsUsedAndPairsNeedBothArms) {
  // The same claims at 3 seeds: nothing is decided yet, and a sweep whose B
  // arm has fewer seeds pairs only the shared ones.
  std::string three = kUserSweep;
  three.replace(three.find("\"seeds\": 10"), 11, "\"seeds\": 3");
  const std::string db = Path("three.db");
  RunSweep(three, db);
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  ASSERT_TRUE(reader.ok());
  absl::StatusOr<std::optional<SweepClaims>> s = EvaluateSweepClaims(**reader, "user");
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_TRUE(s->has_value());
  for (const ClaimResult& c : (*s)->claims) {
    EXPECT_EQ(c.seeds, (std::vector<int64_t>{1, 2, 3})) << c.claim.name();
    EXPECT_EQ(c.family_verdict, stats::Verdict::kUndecided) << c.claim.name();
  }
  EXPECT_EQ(EvaluateSweepClaims(**reader, "nope").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ClaimsStoreTest, SweepsWithoutClaimsGetNothing) {
  const std::string db = Path("plain.db");
  RunSweep(R"({"name": "plain", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 20}]})",
           db);
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  ASSERT_TRUE(reader.ok());
  absl::StatusOr<std::vector<SweepClaims>> all = EvaluateStoreClaims(**reader, std::nullopt);
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_TRUE(all->empty());
  const Result r = Cli({"claims", "--db", db});
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("states claims"), std::string::npos) << r.out;
}

TEST_F(ClaimsStoreTest, ClaimsCommandPrintsEveryClaimAndNamesWhatIsWrong) {
  const std::string db = Path("cli.db");
  RunSweep(kUserSweep, db);
  Result r = Cli({"claims", "--db", db, "--sweep", "user"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  for (const char* want :
       {"claim mmrl4-mostly-under-30: held", "claim two-modules-beat-four: undecided at 10 seeds",
        "source:    assumption: plainly true",
        "arms:      A: agent=mmrl modules=2 vs B: "
        "agent=mmrl modules=4",
        "seeds:     10 used (1..10)", "interval:  [", "family-wise alpha 0.05"}) {
    EXPECT_NE(r.out.find(want), std::string::npos) << want << "\n" << r.out;
  }
  r = Cli({"claims", "--help"});
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("usage: mmrl claims --db FILE"), std::string::npos);
  EXPECT_TRUE(r.err.empty());
  r = Cli({"claims"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--db is required"), std::string::npos);
  EXPECT_EQ(Cli({"claims", "--db", db, "--colour"}).code, kExitUsage);
  r = Cli({"claims", "--db", Path("missing.db")});
  EXPECT_EQ(r.code, kExitFailure);
  EXPECT_NE(r.err.find("missing.db"), std::string::npos);
  EXPECT_FALSE(fs::exists(Path("missing.db")));
  r = Cli({"claims", "--db", db, "--sweep", "other"});
  EXPECT_EQ(r.code, kExitFailure);
  EXPECT_NE(r.err.find("no sweep 'other'"), std::string::npos) << r.err;
}

TEST_F(ClaimsStoreTest, BadClaimsExitTwoAndWriteNothing) {
  const std::string db = Path("bad.db");
  struct Case {
    std::string from, to, message;
  } cases[] = {
      {R"("modules": 2}})", R"("modules": 8}})", "claims[1].arm_a: selects no run of the sweep"},
      {R"("kind": "FINAL"})", R"("kind": "TRIAL_METRIC", "metric": "speed"})",
       "claims[1].statistic.metric: unknown metric 'speed'"},
      {R"("threshold": 0.5})", R"("threshold": 0.5, "alpha": 1})",
       "claims[0].alpha: must be in (0, 1)"},
      {R"("relation": "BETTER"})", R"("relation": "NOT_WORSE", "margin": -2})",
       "claims[1].margin: must be > 0"},
      {R"("kind": "FINAL"})", R"("kind": "CHECK", "check": "fig9"})",
       "claims[1].statistic.check: unknown check 'fig9' (the registered checks: "
       "hunting-specialised, "},
      {R"("relation": "BETTER"})", R"("relation": "BETTER", "a_scale": -2})",
       "claims[1].a_scale: must be > 0"},
      {R"("threshold": 0.5})", R"("threshold": 0.5, "a_scale": 2})",
       "claims[0].a_scale: AT_LEAST takes no a_scale"},
      {R"("kind": "FINAL"})", R"("kind": "MODULE_METRIC", "metric": "a21"})",
       "claims[1].statistic.metric: unknown module metric 'a21' (hunting runs of mmrl report: "
       "responsibility, likelihood)"},
      {R"("kind": "FINAL"})",
       R"("kind": "MODULE_METRIC", "metric": "likelihood", "higher_is_better": true,
          "module": 2})",
       "claims[1].statistic.module: must be in [0, 1] (the runs have 2 modules), got 2"},
      {R"("kind": "FINAL"})", R"("kind": "MODULE_METRIC", "metric": "likelihood"})",
       "claims[1].statistic.higher_is_better: say which way is better"},
      {R"("kind": "FINAL"})", R"("kind": "FINAL", "module": 1})",
       "claims[1].statistic.module: module and module_reduce belong to MODULE_METRIC only"},
  };
  for (const Case& c : cases) {
    std::string json = kUserSweep;
    const size_t at = json.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    json.replace(at, c.from.size(), c.to);
    for (const char* command : {"run-sweep", "local"}) {
      const Result r = Cli({command, Write("bad.json", json), "--db", db});
      EXPECT_EQ(r.code, kExitUsage) << command << ": " << r.err;
      EXPECT_NE(r.err.find(c.message), std::string::npos) << command << ": " << r.err;
      EXPECT_FALSE(fs::exists(db)) << command;
    }
  }
}

TEST_F(ClaimsStoreTest, ModuleMetricClaimReadsTheStoredModuleRows) {
  // MMRL(4)'s largest responsibility over the last fifth (trials 321..400),
  // per seed, as SQL computes it from module_trials.
  std::string json = kUserSweep;
  const std::string from = R"("statistic": {"kind": "SUCCESS", "success_steps": 30},)";
  ASSERT_NE(json.find(from), std::string::npos);
  json.replace(json.find(from), from.size(),
               R"("statistic": {"kind": "MODULE_METRIC", "metric": "responsibility",
                                "module_reduce": "MAX"},)");
  const std::string db = Path("m.db");
  RunSweep(json, db);
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  ASSERT_TRUE(reader.ok()) << reader.status();
  absl::StatusOr<std::optional<SweepClaims>> s = EvaluateSweepClaims(**reader, "user");
  ASSERT_TRUE(s.ok() && s->has_value()) << s.status();
  const ClaimResult& c = (**s).claims[0];
  ASSERT_TRUE(c.status.ok()) << c.status;
  EXPECT_EQ(c.stats_claim.method, stats::Method::kBettingMean);
  EXPECT_EQ(c.stats_claim.lo, 0);
  EXPECT_EQ(c.stats_claim.hi, 1);
  ASSERT_EQ(c.a_values.size(), 10u);
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(h,
                               "SELECT r.seed, avg(m) FROM (SELECT run_id, trial, "
                               "max(responsibility) AS m FROM module_trials WHERE trial > 320 "
                               "GROUP BY run_id, trial) JOIN runs r USING(run_id) WHERE "
                               "r.run_key LIKE 'hunting/mmrl/modules=4/%' GROUP BY r.seed "
                               "ORDER BY r.seed",
                               -1, &st, nullptr),
            SQLITE_OK);
  size_t i = 0;
  while (sqlite3_step(st) == SQLITE_ROW) {
    ASSERT_LT(i, c.a_values.size());
    EXPECT_NEAR(c.a_values[i], sqlite3_column_double(st, 1), 1e-12) << "seed " << i + 1;
    EXPECT_GT(c.a_values[i], 0.25);  // the largest of 4 responsibilities summing to 1
    ++i;
  }
  EXPECT_EQ(i, 10u);
  sqlite3_finalize(st);
  sqlite3_close(h);
}

// The same arms with a claim of every kind of parameter: a rate, a bounded
// mean (betting), q by sign, and two seed-paired mean differences (betting).
constexpr char kEveryKindSweep[] = R"({"name": "kinds", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "mmrl", "grid": [{"key": "modules", "values": [2, 4]}]}],
    "seeds": 8, "trials": 400}],
  "claims": [
    {"name": "rate", "statistic": {"kind": "SUCCESS", "success_steps": 30},
     "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "AT_LEAST",
     "threshold": 0.5},
    {"name": "mean", "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "AT_MOST",
     "threshold": 30},
    {"name": "sign", "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
     "arm_b": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "BETTER"},
    {"name": "not-worse", "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
     "arm_b": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "NOT_WORSE",
     "margin": 5},
    {"name": "equivalent", "statistic": {"kind": "FINAL"},
     "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
     "arm_b": {"agent": "mmrl", "where": {"modules": 4}}, "relation": "EQUIVALENT",
     "margin": 5}]})";

SweepClaims Evaluated(const std::string& db, const std::string& sweep) {
  absl::StatusOr<std::unique_ptr<store::ResultsReader>> reader = store::ResultsReader::Open(db);
  EXPECT_TRUE(reader.ok()) << reader.status();
  absl::StatusOr<std::optional<SweepClaims>> s = EvaluateSweepClaims(**reader, sweep);
  EXPECT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->has_value());
  return **s;
}

TEST_F(ClaimsStoreTest, HistoryHasAStepPerSeedEndingAtTheEvaluation) {
  const std::string db = Path("kinds.db");
  RunSweep(kEveryKindSweep, db);
  const SweepClaims s = Evaluated(db, "kinds");
  ASSERT_EQ(s.claims.size(), 5u);
  const stats::Method methods[] = {stats::Method::kRate, stats::Method::kBettingMean,
                                   stats::Method::kSign, stats::Method::kMeanDifference,
                                   stats::Method::kMeanDifference};
  for (size_t k = 0; k < s.claims.size(); ++k) {
    const ClaimResult& c = s.claims[k];
    SCOPED_TRACE(c.claim.name());
    ASSERT_TRUE(c.status.ok()) << c.status;
    EXPECT_EQ(c.stats_claim.method, methods[k]);
    ASSERT_EQ(c.history.size(), 8u);
    ASSERT_EQ(c.history.size(), c.seeds.size());
    for (size_t i = 0; i < c.history.size(); ++i) {
      EXPECT_EQ(c.history[i].seed, c.seeds[i]);  // in seed order
      EXPECT_EQ(c.history[i].seeds, static_cast<int64_t>(i + 1));
    }
    // The last step is the final evaluation, exactly.
    EXPECT_EQ(c.history.back().interval.lo, c.evaluation.interval.lo);
    EXPECT_EQ(c.history.back().interval.hi, c.evaluation.interval.hi);
    EXPECT_EQ(c.history.back().seeds, c.evaluation.seeds);
    EXPECT_EQ(c.history.back().verdict, c.own_verdict);
    // Nested: every CS of stats/ reports its running intersection
    // (stats/interval.h), so no step widens it on either side.
    for (size_t i = 1; i < c.history.size(); ++i) {
      EXPECT_GE(c.history[i].interval.lo, c.history[i - 1].interval.lo) << "step " << i;
      EXPECT_LE(c.history[i].interval.hi, c.history[i - 1].interval.hi) << "step " << i;
      EXPECT_LE(c.history[i].interval.lo, c.history[i].interval.hi) << "step " << i;
    }
    // It narrowed: the first seed leaves most of the range open.
    EXPECT_LT(c.history.back().interval.Width(), c.history.front().interval.Width());
  }
}

TEST_F(ClaimsStoreTest, HistoryStepIsTheEvaluationAtThatManySeeds) {
  // The interval after 3 of 8 seeds is the one a store of seeds 1..3 gives:
  // a run is a pure function of (configuration, seed).
  std::string three = kEveryKindSweep;
  three.replace(three.find("\"seeds\": 8"), 10, "\"seeds\": 3");
  const std::string db8 = Path("eight.db"), db3 = Path("three.db");
  RunSweep(kEveryKindSweep, db8);
  RunSweep(three, db3);
  const SweepClaims s8 = Evaluated(db8, "kinds"), s3 = Evaluated(db3, "kinds");
  ASSERT_EQ(s8.claims.size(), s3.claims.size());
  for (size_t k = 0; k < s8.claims.size(); ++k) {
    SCOPED_TRACE(s8.claims[k].claim.name());
    ASSERT_GE(s8.claims[k].history.size(), 3u);
    const SeedStep& step = s8.claims[k].history[2];
    EXPECT_EQ(step.seeds, s3.claims[k].evaluation.seeds);
    EXPECT_EQ(step.interval.lo, s3.claims[k].evaluation.interval.lo);
    EXPECT_EQ(step.interval.hi, s3.claims[k].evaluation.interval.hi);
    EXPECT_EQ(step.verdict, s3.claims[k].own_verdict);
  }
}

TEST(ClaimBoundariesTest, EachRelationIsDecidedAgainstItsValues) {
  stats::Claim c;
  c.relation = stats::Relation::kAtLeast;
  c.threshold = 0.9;
  EXPECT_EQ(DecisionBoundaries(c), (std::vector<double>{0.9}));
  c.relation = stats::Relation::kBetter;
  c.method = stats::Method::kSign;
  EXPECT_EQ(DecisionBoundaries(c), (std::vector<double>{0.5}));
  c.method = stats::Method::kMeanDifference;
  EXPECT_EQ(DecisionBoundaries(c), (std::vector<double>{0}));
  c.relation = stats::Relation::kNotWorse;
  c.margin = 2;
  EXPECT_EQ(DecisionBoundaries(c), (std::vector<double>{-2}));
  c.relation = stats::Relation::kEquivalent;
  EXPECT_EQ(DecisionBoundaries(c), (std::vector<double>{-2, 2}));
  c.higher_is_better = false;
  EXPECT_EQ(ParameterText(c), "mean of B - A (lower is better)");
  // Consistent with the verdicts: a CS lying entirely above 1/2 holds "A
  // better" by sign, and the p-values flip at exactly that boundary.
  c = stats::Claim{.relation = stats::Relation::kBetter, .method = stats::Method::kSign};
  absl::StatusOr<stats::Evaluation> e =
      stats::EvaluateClaim(c, std::vector<double>(20, 1), std::vector<double>(20, 0));
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->verdict, stats::Verdict::kHeld);
  EXPECT_GT(e->interval.lo, DecisionBoundaries(c)[0]);
}

TEST(ClaimsExampleTest, ExampleSweepFilePlans) {
  absl::StatusOr<v1::Sweep> sweep =
      runner::ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/examples/claims.json");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  EXPECT_EQ(sweep->claims_size(), 2);
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(*sweep);
  EXPECT_TRUE(runs.ok()) << runs.status();
}

}  // namespace
}  // namespace mmrl::claims
