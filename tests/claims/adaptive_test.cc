// Adaptive seeds (claims/adaptive.h, runner::ReadStudySeeds): reading
// {min, max, batch}, keeping the planned seeds across resubmissions, which
// studies an undecided claim grows, and through the farm: `run-sweep` and
// `local` plan the same batches and write the same trials.
#include "claims/adaptive.h"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/sweep.h"
#include "runner/sweep_growth.h"
#include "tests/client/cli_harness.h"

namespace mmrl::claims {
namespace {

namespace fs = std::filesystem;
using cli::test_support::Cli;

v1::Sweep Parse(const std::string& json) {
  absl::StatusOr<v1::Sweep> s = runner::ParseSweepJson(json);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : v1::Sweep();
}

// Two studies: flat Q against CQ-L with adaptive seeds, and MMRL with 2 fixed
// seeds. "flat-q-better" is a sign claim at family alpha 0.01: n seeds give
// it an e-value of at most 2^n, so it cannot be decided before 7 seeds
// (2^6 = 64 < 2 claims / 0.01); "steps-bounded" (mean steps below 99.5, the
// hunter that never catches its prey is at 100) is on a study of fixed seeds.
std::string TwoStudies(const std::string& seeds) {
  return R"({"name": "adaptive", "studies": [
      {"experiment": "hunting", "agents": [{"agent": "flat-q"}, {"agent": "cql"}],
       "seeds": )" +
         seeds + R"(, "trials": 40},
      {"experiment": "hunting", "agents": [{"agent": "mmrl"}], "seeds": 2, "trials": 40}],
    "claims_alpha": 0.01,
    "claims": [
      {"name": "flat-q-better", "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "flat-q"},
       "arm_b": {"agent": "cql"}, "relation": "BETTER"},
      {"name": "steps-bounded", "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "mmrl"},
       "relation": "AT_MOST", "threshold": 99.5}]})";
}

TEST(StudySeedsTest, ANumberIsFixedAndARangeStartsAtItsMin) {
  const v1::Sweep fixed = Parse(TwoStudies("3"));
  absl::StatusOr<runner::StudySeeds> s = runner::ReadStudySeeds(fixed.studies(0), "studies[0]");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_FALSE(s->adaptive);
  EXPECT_EQ(s->planned, 3);
  v1::Sweep range = Parse(TwoStudies(R"({"min": 2, "max": 6, "batch": 2})"));
  s = runner::ReadStudySeeds(range.studies(0), "studies[0]");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->adaptive);
  EXPECT_EQ(s->min, 2);
  EXPECT_EQ(s->max, 6);
  EXPECT_EQ(s->batch, 2);
  EXPECT_EQ(s->planned, 2);
  // The expansion plans min seeds; the size check counts max.
  EXPECT_EQ(runner::CountSweepRuns(range), 2u * 2 + 2);
  EXPECT_EQ(runner::CountSweepRuns(range, /*at_most=*/true), 2u * 6 + 2);
  range.mutable_studies(0)->set_planned_seeds(4);
  EXPECT_EQ(runner::ExpandSweep(range)->size(), 2u * 4 + 2);
}

TEST(StudySeedsTest, BadSeedsNameTheirField) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"min": 10, "max": 5, "batch": 1})", "studies[0].seeds.max: must be >= min (10), got 5"},
      {R"({"min": 0, "max": 5, "batch": 1})", "studies[0].seeds.min: must be in [1, 100000]"},
      {R"({"min": 1, "max": 5})", "studies[0].seeds.batch: must be in [1, 100000], got 0"},
      {R"({"min": 1, "max": 5, "btach": 1})", "btach"},
      {"2.5", "studies[0].seeds: must be a whole number"},
      {"-3", "studies[0].seeds: must be a whole number"},
      {R"("ten")", "studies[0].seeds: required"},
  };
  for (const auto& [seeds, error] : cases) {
    absl::StatusOr<std::vector<runner::ExpandedRun>> runs =
        runner::ExpandSweep(Parse(TwoStudies(seeds)));
    ASSERT_FALSE(runs.ok()) << seeds;
    EXPECT_EQ(runs.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(runs.status().message().find(error), std::string::npos) << runs.status();
  }
  // Past --max-runs-per-sweep at max, although min fits: refused up front.
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs =
      runner::ExpandSweep(Parse(TwoStudies(R"({"min": 1, "max": 100, "batch": 1})")), 100);
  ASSERT_FALSE(runs.ok());
  EXPECT_NE(runs.status().message().find("202 runs at its adaptive seeds' max"), std::string::npos)
      << runs.status();
}

TEST(StudySeedsTest, AResubmissionKeepsThePlannedSeedsAndMayRaiseMaxButNotDropSeeds) {
  v1::Sweep stored = Parse(TwoStudies(R"({"min": 2, "max": 6, "batch": 2})"));
  stored.mutable_studies(0)->set_planned_seeds(6);
  const v1::Sweep file = Parse(TwoStudies(R"({"min": 2, "max": 6, "batch": 2})"));
  const v1::Sweep again = runner::WithPlannedSeeds(stored, file);
  EXPECT_EQ(again.studies(0).planned_seeds(), 6);
  EXPECT_EQ(runner::SweepGrowthError(stored, again), "");
  // max raised: allowed, the planned seeds kept.
  const v1::Sweep raised =
      runner::WithPlannedSeeds(stored, Parse(TwoStudies(R"({"min": 2, "max": 10, "batch": 2})")));
  EXPECT_EQ(raised.studies(0).planned_seeds(), 6);
  EXPECT_EQ(runner::SweepGrowthError(stored, raised), "");
  // max below the planned seeds: refused, naming the field.
  const v1::Sweep cut =
      runner::WithPlannedSeeds(stored, Parse(TwoStudies(R"({"min": 2, "max": 4, "batch": 2})")));
  EXPECT_EQ(runner::SweepGrowthError(stored, cut),
            "studies[0].seeds: 6 -> 4 planned (seeds can only be added)");
}

// A decision of the two claims of TwoStudies: `undecided_one` and `bounded` verdicts.
SweepClaims Decided(const v1::Sweep& sweep, stats::Verdict undecided_one, stats::Verdict bounded) {
  SweepClaims d;
  d.sweep = sweep.name();
  for (int i = 0; i < sweep.claims_size(); ++i) {
    ClaimResult& r = d.claims.emplace_back();
    r.claim = sweep.claims(i);
    r.family_verdict = i == 0 ? undecided_one : bounded;
  }
  return d;
}

TEST(NextSeedBatchTest, GrowsOnlyTheStudiesAnUndecidedClaimSelectsUpToTheirMax) {
  v1::Sweep sweep = Parse(TwoStudies(R"({"min": 2, "max": 5, "batch": 2})"));
  ASSERT_TRUE(HasAdaptiveSeeds(sweep));
  // Undecided flat-q-better selects flat-q and cql: study 0 only (study 1 is fixed anyway).
  absl::StatusOr<std::optional<SeedBatch>> b =
      NextSeedBatch(sweep, Decided(sweep, stats::Verdict::kUndecided, stats::Verdict::kHeld));
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_TRUE(b->has_value());
  EXPECT_EQ((*b)->grown.studies(0).planned_seeds(), 4);
  EXPECT_EQ((*b)->grown.studies(1).planned_seeds(), 0);
  ASSERT_EQ((*b)->lines.size(), 1u);
  EXPECT_EQ((*b)->lines[0], "studies[0]: seeds 3-4 (undecided at 2 seeds: flat-q-better)");
  // The same given the sweep's expansion (run-sweep passes its plan's).
  absl::StatusOr<std::vector<runner::ExpandedRun>> runs = runner::ExpandSweep(sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  absl::StatusOr<std::optional<SeedBatch>> given = NextSeedBatch(
      sweep, Decided(sweep, stats::Verdict::kUndecided, stats::Verdict::kHeld), &*runs);
  ASSERT_TRUE(given.ok() && given->has_value()) << given.status();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals((*given)->grown, (*b)->grown));
  EXPECT_EQ((*given)->lines, (*b)->lines);
  // The next batch is cut at max (5), then nothing more.
  sweep = (*b)->grown;
  b = NextSeedBatch(sweep, Decided(sweep, stats::Verdict::kUndecided, stats::Verdict::kHeld));
  ASSERT_TRUE(b.ok() && b->has_value());
  EXPECT_EQ((*b)->grown.studies(0).planned_seeds(), 5);
  sweep = (*b)->grown;
  b = NextSeedBatch(sweep, Decided(sweep, stats::Verdict::kUndecided, stats::Verdict::kHeld));
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->has_value());
  // Every claim decided ("did not hold" is decided too): nothing to add.
  sweep = Parse(TwoStudies(R"({"min": 2, "max": 5, "batch": 2})"));
  b = NextSeedBatch(sweep, Decided(sweep, stats::Verdict::kDidNotHold, stats::Verdict::kHeld));
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->has_value());
  // A claim that could not be evaluated grows nothing.
  SweepClaims broken = Decided(sweep, stats::Verdict::kUndecided, stats::Verdict::kHeld);
  broken.claims[0].status = absl::FailedPreconditionError("no done run");
  b = NextSeedBatch(sweep, broken);
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->has_value());
}

class AdaptiveFarmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("adaptive_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  // run_key and every trial's steps, in run key order.
  static std::string Trials(const std::string& db) {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    std::string all;
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h,
                                 "SELECT r.run_key, t.trial, t.steps FROM trials t JOIN runs r "
                                 "USING(run_id) ORDER BY 1, 2",
                                 -1, &st, nullptr),
              SQLITE_OK);
    while (sqlite3_step(st) == SQLITE_ROW) {
      for (int c = 0; c < 3; ++c) {
        all += reinterpret_cast<const char*>(sqlite3_column_text(st, c));
        all += '|';
      }
      all += '\n';
    }
    sqlite3_finalize(st);
    sqlite3_close(h);
    return all;
  }
  fs::path dir_;
};

TEST_F(AdaptiveFarmTest, MaxBelowMinIsBadUsageAndCreatesNoDatabase) {
  const std::string sweep = Write("bad.json", TwoStudies(R"({"min": 10, "max": 5, "batch": 5})"));
  for (const char* command : {"run-sweep", "local"}) {
    const auto r = Cli({command, sweep, "--db", Path("bad.db"), "--quiet"});
    EXPECT_EQ(r.code, kExitUsage) << command;
    EXPECT_NE(r.err.find("studies[0].seeds.max: must be >= min (10), got 5"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(Path("bad.db"))) << command;
  }
}

TEST_F(AdaptiveFarmTest, RunSweepAndLocalAddTheSameBatchesUntilMaxAndResumeWithoutRerunning) {
  const std::string sweep = Write("s.json", TwoStudies(R"({"min": 2, "max": 6, "batch": 2})"));
  const auto in_process = Cli({"run-sweep", sweep, "--db", Path("a.db"), "--quiet"});
  ASSERT_EQ(in_process.code, 0) << in_process.err;
  // 2 then 4 then 6 seeds of study 0 (2 arms), study 1's 2 runs: 14 runs.
  EXPECT_NE(
      in_process.out.find("adding studies[0]: seeds 3-4 (undecided at 2 seeds: flat-q-better)"),
      std::string::npos)
      << in_process.out;
  EXPECT_NE(in_process.out.find("adding studies[0]: seeds 5-6"), std::string::npos);
  EXPECT_EQ(in_process.out.find("seeds 7-"), std::string::npos) << in_process.out;
  EXPECT_NE(in_process.out.find("claim flat-q-better: undecided at 6 seeds"), std::string::npos)
      << in_process.out;
  // steps-bounded's betting interval is still [0, 100] at 2 seeds, but its
  // study's seeds are fixed: it never grows.
  EXPECT_NE(in_process.out.find("claim steps-bounded: undecided at 2 seeds"), std::string::npos)
      << in_process.out;

  const auto local = Cli({"local", sweep, "--db", Path("b.db"), "--workers", "2", "--quiet"});
  ASSERT_EQ(local.code, 0) << local.err;
  EXPECT_NE(local.out.find("14/14 runs done"), std::string::npos) << local.out;
  EXPECT_NE(local.out.find("claim flat-q-better: undecided at 6 seeds"), std::string::npos);
  const std::string trials = Trials(Path("a.db"));
  EXPECT_EQ(std::count(trials.begin(), trials.end(), '\n'), 14 * 40);
  EXPECT_EQ(Trials(Path("b.db")), trials);

  // The same file again: the planned seeds are kept, nothing runs.
  const auto again = Cli({"run-sweep", sweep, "--db", Path("a.db"), "--quiet"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("14 runs (14 already done, 0 to run)"), std::string::npos) << again.out;
  // max raised to 8 (through the coordinator): one batch more, the rest kept.
  const std::string raised =
      Write("raised.json", TwoStudies(R"({"min": 2, "max": 8, "batch": 2})"));
  const auto more = Cli({"local", raised, "--db", Path("b.db"), "--workers", "2", "--quiet"});
  ASSERT_EQ(more.code, 0) << more.err;
  EXPECT_NE(more.out.find("18/18 runs done"), std::string::npos) << more.out;
  const std::string grown = Trials(Path("b.db"));
  for (size_t at = 0, end = 0; (end = trials.find('\n', at)) != std::string::npos; at = end + 1) {
    ASSERT_NE(grown.find(trials.substr(at, end - at + 1)), std::string::npos);
  }
  // max below the planned seeds: refused, nothing written.
  const std::string cut = Write("cut.json", TwoStudies(R"({"min": 2, "max": 4, "batch": 2})"));
  const auto refused = Cli({"run-sweep", cut, "--db", Path("b.db"), "--quiet"});
  EXPECT_EQ(refused.code, kExitUsage);
  EXPECT_NE(refused.err.find("studies[0].seeds: 8 -> 4 planned"), std::string::npos) << refused.err;
  EXPECT_EQ(Trials(Path("b.db")), grown);
}

}  // namespace
}  // namespace mmrl::claims
