// The report end to end on synthetic stores (bench/synthetic_store.h): the
// per-run reduction against direct SQL, the scorecard's verdicts, escaping of
// hostile names, read-only access, schema tolerance, and the `mmrl report`
// command's exit codes.
#include "dashboard/report.h"
#include "dashboard/sections/fig2.h"

#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "base/file.h"
#include "bench/synthetic_store.h"
#include "client/cli.h"
#include "dashboard/analysis.h"
#include "dashboard/html.h"
#include "dashboard/report_data.h"
#include "tests/dashboard/report_test_util.h"

namespace mmrl::dashboard {
namespace {

namespace fs = std::filesystem;
using testing::Claim;
using testing::Sql;
using testing::SqlDouble;

constexpr char kAttack[] = "</script><img src=x onerror=alert(1)>";

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::path(::testing::TempDir()) /
        ("report_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Make(const bench::SyntheticOptions& options, const std::string& name = "s.db") {
    const std::string path = Path(name);
    const absl::Status s = bench::WriteSyntheticStore(path, options);
    EXPECT_TRUE(s.ok()) << s;
    return path;
  }
  fs::path dir_;
};

bench::SyntheticOptions PaperLike() {
  bench::SyntheticOptions o;
  o.sweep_name = "figure2";
  o.runs = 30;  // 10 seeds of each agent
  o.trials = 1000;
  return o;
}

TEST_F(ReportTest, AggregatesMatchDirectSql) {
  const std::string db = Make(PaperLike());
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->runs.size(), 30u);
  ASSERT_EQ(data->groups.size(), 3u);
  for (const Group& g : data->groups) EXPECT_EQ(g.runs.size(), 10u) << g.agent;
  for (size_t i = 0; i < data->runs.size(); i += 7) {
    const RunInfo& r = data->runs[i];
    const RunAggregate& a = data->aggregates[i];
    const std::string id = std::to_string(r.run_id);
    EXPECT_EQ(a.final_first, 801);
    EXPECT_NEAR(a.final_steps,
                SqlDouble(db, "SELECT avg(steps) FROM trials WHERE trial > 800 AND run_id = " + id),
                1e-12);
    EXPECT_NEAR(
        a.final_reward,
        SqlDouble(db, "SELECT avg(reward) FROM trials WHERE trial > 800 AND run_id = " + id), 1e-9);
    ASSERT_EQ(a.bin_steps.size(), 5u);  // 200-trial epochs
    EXPECT_NEAR(a.bin_steps[1],
                SqlDouble(db,
                          "SELECT avg(steps) FROM trials WHERE trial BETWEEN 201 AND 400 AND "
                          "run_id = " +
                              id),
                1e-12);
    EXPECT_EQ(a.specialisation.has_value(), r.agent != "flat-q") << r.agent;
  }
}

TEST_F(ReportTest, ScorecardVerdictsComeFromTheData) {
  const std::string db = Make(PaperLike());
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  std::vector<GroupStats> stats = ComputeGroupStats(*data);
  std::vector<ClaimResult> claims = ComputeSectionRows(*data, stats);
  const ClaimResult* near_optimal = Claim(claims, "close to the minimal number of steps");
  ASSERT_NE(near_optimal, nullptr);
  EXPECT_EQ(near_optimal->verdict, Verdict::kHeld) << near_optimal->measured;
  EXPECT_NE(near_optimal->band.find("3.04"), std::string::npos) << near_optimal->band;
  EXPECT_EQ(Claim(claims, "flat Q stays far")->verdict, Verdict::kHeld);
  EXPECT_EQ(Claim(claims, "prediction model")->verdict, Verdict::kHeld);
  EXPECT_EQ(Claim(claims, "MLQC(2) learns the swing-up")->verdict, Verdict::kNotRun);

  // The specialisation claim counts exactly the runs MeasureSpecialisation calls one-to-one.
  int one_to_one = 0, mmrl_runs = 0;
  for (size_t i = 0; i < data->runs.size(); ++i) {
    if (data->runs[i].agent != "mmrl") continue;
    ++mmrl_runs;
    one_to_one += data->aggregates[i].specialisation->one_to_one ? 1 : 0;
  }
  const ClaimResult* spec = Claim(claims, "specialise one-to-one");
  EXPECT_NE(spec->measured.find(std::to_string(one_to_one) + "/" + std::to_string(mmrl_runs)),
            std::string::npos)
      << spec->measured;
  EXPECT_EQ(spec->verdict, one_to_one >= 0.8 * mmrl_runs ? Verdict::kHeld : Verdict::kNotHeld);

  // Make MMRL as slow as flat Q: the same claims now fail.
  Sql(db,
      "UPDATE trials SET steps = 50 WHERE run_id IN (SELECT run_id FROM runs WHERE agent = "
      "'mmrl')");
  data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  stats = ComputeGroupStats(*data);
  claims = ComputeSectionRows(*data, stats);
  EXPECT_EQ(Claim(claims, "close to the minimal number of steps")->verdict, Verdict::kNotHeld);
  EXPECT_EQ(Claim(claims, "MMRL learns fast")->verdict, Verdict::kNotHeld);
  EXPECT_EQ(Claim(claims, "flat Q stays far")->verdict, Verdict::kNotHeld);
}

TEST_F(ReportTest, HostileSweepNameIsEscapedEverywhere) {
  bench::SyntheticOptions o = PaperLike();
  o.sweep_name = kAttack;
  o.runs = 9;
  o.trials = 400;
  const std::string db = Make(o);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::string(kAttack));
  ASSERT_TRUE(data.ok()) << data.status();
  ReportSummary summary;
  const std::string html = RenderReport(*data, &summary);
  EXPECT_EQ(html.find(kAttack), std::string::npos);
  // No markup from the database before the inlined libraries (vega-embed's own
  // code holds an "<img" template string).
  const std::string page = html.substr(0, html.find("<p class=\"meta\">Generated by"));
  EXPECT_EQ(page.find("<img"), std::string::npos);
  EXPECT_NE(html.find(EscapeHtml(kAttack)), std::string::npos);  // shown as text
  EXPECT_GE(summary.charts, 4);
  // Every <script> that opens is closed by our own markup: one per chart spec,
  // one per inlined library, and the page script.
  size_t opens = 0, closes = 0;
  for (size_t p = html.find("<script"); p != std::string::npos; p = html.find("<script", p + 1))
    ++opens;
  for (size_t p = html.find("</script"); p != std::string::npos; p = html.find("</script", p + 1))
    ++closes;
  EXPECT_EQ(opens, closes);
  EXPECT_EQ(opens, static_cast<size_t>(summary.charts) + 3 + 1);
}

TEST_F(ReportTest, OpensTheDatabaseReadOnly) {
  const std::string db = Make(PaperLike());
  const std::string before = ReadFile(db).value();
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_EQ(ReadFile(db).value(), before);
  // A missing file is an error, and is not created.
  EXPECT_FALSE(LoadReportData(Path("missing.db"), std::nullopt).ok());
  EXPECT_FALSE(fs::exists(Path("missing.db")));
  // An unknown sweep is NOT_FOUND.
  EXPECT_TRUE(absl::IsNotFound(LoadReportData(db, std::string("nope")).status()));
}

TEST_F(ReportTest, RefusesADatabaseThatIsNotAStore) {
  Sql(Path("other.db"), "CREATE TABLE runs(x INTEGER)");
  const absl::StatusOr<ReportData> data = LoadReportData(Path("other.db"), std::nullopt);
  EXPECT_TRUE(absl::IsFailedPrecondition(data.status())) << data.status();
  std::ofstream(Path("text.db")) << "not a database at all, just some text padding it out\n";
  EXPECT_FALSE(LoadReportData(Path("text.db"), std::nullopt).ok());
}

TEST_F(ReportTest, PendulumColumnsAreUsedWhenPresent) {
  bench::SyntheticOptions o = PaperLike();
  o.runs = 9;
  o.trials = 400;
  o.pendulum_runs = 8;
  o.pendulum_trials = 60;
  const std::string db = Make(o);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_TRUE(data->has_t_up);
  EXPECT_TRUE(data->has_a21);
  EXPECT_FALSE(data->a21.empty());
  EXPECT_FALSE(data->other_snapshots.empty());
  // Trials to criterion from upright_time: the first trial of 3 successes in a row.
  for (size_t i = 0; i < data->runs.size(); ++i) {
    if (data->runs[i].experiment != "pendulum") continue;
    const std::string id = std::to_string(data->runs[i].run_id);
    const double first_success = SqlDouble(
        db,
        "SELECT coalesce(min(trial), -1) FROM trials WHERE upright_time >= 10 AND run_id = " + id);
    const double L = data->aggregates[i].trials_to_criterion;
    if (first_success < 0) {
      EXPECT_TRUE(std::isinf(L));
    } else {
      EXPECT_GE(L, first_success);  // the synthetic runs never fall back once learned
      EXPECT_EQ(L, first_success);
    }
  }
  const std::vector<GroupStats> stats = ComputeGroupStats(*data);
  const std::vector<ClaimResult> claims = ComputeSectionRows(*data, stats);
  EXPECT_NE(Claim(claims, "MLQC(2) learns the swing-up")->verdict, Verdict::kNotRun);
  EXPECT_NE(Claim(claims, "actor-critic is much slower")->verdict, Verdict::kNotRun);
  ReportSummary with;
  RenderReport(*data, &with);

  // The same hunting data without pendulum runs draws fewer charts.
  o.pendulum_runs = 0;
  absl::StatusOr<ReportData> hunting_only = LoadReportData(Make(o, "h.db"), std::nullopt);
  ASSERT_TRUE(hunting_only.ok());
  ReportSummary without;
  RenderReport(*hunting_only, &without);
  EXPECT_GT(with.charts, without.charts);
  // The synthetic sweeps state no claims: the scorecard (the paper's sweeps'
  // claims) has no row, and the page still renders its section.
  EXPECT_EQ(without.claims, 0);
  EXPECT_EQ(with.claims, 0);
  EXPECT_NE(RenderReport(*hunting_only).find("<section id=\"scorecard\">"), std::string::npos);
}

TEST_F(ReportTest, SensitivityChartsForSweptParameters) {
  bench::SyntheticOptions o = PaperLike();
  o.param_values = 3;
  o.runs = 27;
  o.trials = 400;
  absl::StatusOr<ReportData> data = LoadReportData(Make(o), std::nullopt);
  ASSERT_TRUE(data.ok());
  EXPECT_EQ(data->groups.size(), 9u);
  const std::string html = RenderReport(*data);
  EXPECT_NE(html.find("\"title\":\"eta_f (figure2, hunting)\""), std::string::npos);
  EXPECT_NE(html.find("\"title\":\"eta (figure2, hunting)\""), std::string::npos);
  // eta = 0.1 is flat Q's and CQ-L's default: those groups are the default
  // configuration (their keys name eta) and Figure 2 draws them; MMRL's
  // eta_f values (0.05-0.15) all differ from its default 0.2.
  const Figure2Groups f2 = PickFigure2Groups(*data);
  ASSERT_GE(f2.flat_q, 0);
  ASSERT_GE(f2.cql, 0);
  EXPECT_EQ(f2.mmrl, -1);
  EXPECT_EQ(data->groups[f2.flat_q].label, "eta=0.1 trials=400");
  EXPECT_TRUE(data->groups[f2.cql].is_default);
  for (const Group& g : data->groups) {
    EXPECT_EQ(g.is_default, g.agent != "mmrl" && g.label == "eta=0.1 trials=400") << g.label;
  }
}

TEST(SnapshotParseTest, NumberArrays) {
  absl::StatusOr<std::vector<double>> v = ParseNumberArray("[1, null,2.5e-1 ,-3]");
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->size(), 4u);
  EXPECT_EQ((*v)[0], 1.0);
  EXPECT_TRUE(std::isnan((*v)[1]));
  EXPECT_EQ((*v)[2], 0.25);
  EXPECT_EQ((*v)[3], -3.0);
  EXPECT_TRUE(ParseNumberArray("[]").ok());
  EXPECT_FALSE(ParseNumberArray("{}").ok());
  EXPECT_FALSE(ParseNumberArray("[1,,2]").ok());
  EXPECT_FALSE(ParseNumberArray("[1 2]").ok());
}

// ---- mmrl report ------------------------------------------------------------

struct CliResult {
  int code;
  std::string out, err;
};

CliResult Report(const std::vector<std::string>& args) {
  std::vector<std::string> full = {"report"};
  full.insert(full.end(), args.begin(), args.end());
  std::ostringstream out, err;
  const int code = cli::Main(full, out, err);
  return {code, out.str(), err.str()};
}

TEST_F(ReportTest, CommandExitCodes) {
  const std::string db = Make(PaperLike());
  const std::string out = Path("r.html");
  EXPECT_EQ(Report({"--help"}).code, kExitOk);
  EXPECT_EQ(Report({"--db", db}).code, kExitUsage);
  EXPECT_EQ(Report({"--out", out}).code, kExitUsage);
  EXPECT_EQ(Report({"--db", db, "--out", out, "--frobnicate"}).code, kExitUsage);
  EXPECT_EQ(Report({"--db", db, "--out", out, "extra"}).code, kExitUsage);
  EXPECT_FALSE(fs::exists(out));
  CliResult r = Report({"--db", Path("missing.db"), "--out", out});
  EXPECT_EQ(r.code, kExitFailure);
  EXPECT_FALSE(fs::exists(Path("missing.db")));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(Report({"--db", db, "--out", out, "--sweep", "nope"}).code, kExitFailure);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(Report({"--db", db, "--out", Path("no/such/dir/r.html")}).code, kExitFailure);
  r = Report({"--db", db, "--out", out, "--sweep", "figure2"});
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("30 runs"), std::string::npos) << r.out;
  const std::string html = ReadFile(out).value();
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("vega-embed"), std::string::npos);
  EXPECT_FALSE(fs::exists(out + ".tmp"));
  // Deterministic: the same database gives the same bytes.
  ASSERT_EQ(Report({"--db", db, "--out", Path("r2.html"), "--sweep", "figure2"}).code, 0);
  EXPECT_EQ(ReadFile(Path("r2.html")).value(), html);
}

// The header lists the builds of the finished runs and flags what a reader
// must know: a dirty build, more than one numerics fingerprint, runs of
// unknown provenance. One clean build alone raises no flag.
TEST(ReportHeaderTest, ShowsBuildsAndFlagsDirtyBuildsAndMixedFingerprints) {
  store::BuildGroup clean;
  clean.known = true;
  clean.version = "0.1.0";
  clean.git_commit = "0123456789abcdef0123456789abcdef01234567";
  clean.fingerprint = "00000000000000aa";
  clean.runs = 7;
  clean.hosts = 2;
  ReportData one;
  one.db_path = "x.db";
  one.builds = {clean};
  const std::string quiet = RenderReport(one, nullptr);
  EXPECT_NE(quiet.find("<code>0.1.0 0123456789ab</code>"), std::string::npos);
  EXPECT_NE(quiet.find("(1 build recorded)"), std::string::npos);
  EXPECT_EQ(quiet.find("class=\"flag\""), std::string::npos);

  store::BuildGroup dirty = clean;
  dirty.git_dirty = true;
  dirty.diff_hash = "ffffeeeeddddcccc";
  dirty.fingerprint = "00000000000000bb";
  dirty.runs = 3;
  store::BuildGroup unknown;
  unknown.runs = 4;
  ReportData mixed = one;
  mixed.builds = {clean, dirty, unknown};
  const std::string html = RenderReport(mixed, nullptr);
  EXPECT_NE(html.find("(2 builds recorded)"), std::string::npos);
  EXPECT_NE(html.find("Mixed numerics: 2 fingerprints (00000000000000aa, 00000000000000bb)"),
            std::string::npos);
  EXPECT_NE(html.find("3 runs from dirty builds"), std::string::npos);
  EXPECT_NE(html.find("(diff <code>ffffeeeeddddcccc</code>)"), std::string::npos);
  EXPECT_NE(html.find("4 runs of unknown provenance"), std::string::npos);
}

// A store from before provenance (schema 3, no table) still reports: every
// run's provenance is unknown.
TEST_F(ReportTest, AStoreWithoutProvenanceReportsItUnknown) {
  bench::SyntheticOptions o = PaperLike();
  o.runs = 3;
  o.trials = 50;
  const std::string db = Make(o);
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "DROP TABLE provenance; PRAGMA user_version = 3", nullptr, nullptr,
                         nullptr),
            SQLITE_OK);
  sqlite3_close(raw);
  absl::StatusOr<ReportData> data = LoadReportData(db, std::nullopt);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->builds.size(), 1u);
  EXPECT_FALSE(data->builds[0].known);
  EXPECT_EQ(data->builds[0].runs, 3);
  EXPECT_NE(RenderReport(*data, nullptr).find("3 runs of unknown provenance"), std::string::npos);
}

}  // namespace
}  // namespace mmrl::dashboard
