// `mmrl export`, `mmrl diff` and `mmrl keys`, driven in-process: their
// tables and comparisons, and that bad input (an unknown format, sweep or
// run) exits 2 and writes nothing.
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "absl/strings/str_split.h"
#include "base/exit_codes.h"
#include "runner/config.h"
#include "runner/config_fields.h"
#include "tests/client/cli_harness.h"

namespace mmrl::cli {
namespace {

namespace fs = std::filesystem;
using test_support::Cli;
using test_support::Result;

// flat-q and mmrl on 4 seeds; mmrl with two eta_f values in a second sweep.
const char* kSweep = R"({"name": "pair", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 4, "trials": 50}]})";
const char* kGrid = R"({"name": "grid", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "mmrl", "grid": [{"key": "eta_f", "values": [0.1, 0.2]}]}],
    "seeds": 2, "trials": 50}]})";
// flat-q's seed 1 with a snapshot (not in the run key, but in its
// configuration): a run key that two sweeps hold, naming two runs. (The grid's
// mmrl eta_f=0.2 seeds 1-2 are pair's runs: stored once, linked from both.)
const char* kAgain = R"({"name": "again", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"}], "snapshot_trials": [50], "seeds": 1, "trials": 50}]})";

class CompareCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Per process: ctest -j runs each test of the suite in a process of its own.
    dir_ =
        new fs::path(fs::path(::testing::TempDir()) / ("compare_cli_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    db_ = new std::string((*dir_ / "c.db").string());
    for (const auto& [name, text] : {std::pair("pair.json", kSweep), std::pair("grid.json", kGrid),
                                     std::pair("again.json", kAgain)}) {
      std::ofstream((*dir_ / name).string()) << text;
      const Result r =
          Cli({"run-sweep", (*dir_ / name).string(), "--db", *db_, "--threads", "2", "--quiet"});
      ASSERT_EQ(r.code, kExitOk) << r.err;
    }
    // And a standalone pendulum run (no sweep).
    const Result p = Cli({"run", "--experiment", "pendulum", "--agent", "actor-critic", "--seed",
                          "1", "--trials", "2", "--db", *db_, "--quiet"});
    ASSERT_EQ(p.code, kExitOk) << p.err;
  }
  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }
  static std::string Read(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static std::vector<std::string> Lines(const std::string& text) {
    return absl::StrSplit(text, '\n', absl::SkipEmpty());
  }
  static std::string One(const std::string& sql) {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open_v2(db_->c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
    std::string v;
    if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0))
      v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_close(h);
    return v;
  }
  static fs::path* dir_;
  static std::string* db_;
};
fs::path* CompareCliTest::dir_ = nullptr;
std::string* CompareCliTest::db_ = nullptr;

TEST_F(CompareCliTest, ExportsOneRowPerRunWithTheConfigurationAsColumns) {
  const std::string out = Path("runs.csv");
  const Result r =
      Cli({"export", "--db", *db_, "--format", "csv", "--sweep", "pair", "--out", out});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const std::vector<std::string> lines = Lines(Read(out));
  ASSERT_EQ(lines.size(), 1u + 8u);  // header + 2 agents x 4 seeds
  const std::vector<std::string> header = absl::StrSplit(lines[0], ',');
  const std::vector<std::string> want_head = {
      "run_id", "sweep",        "run_key", "experiment",          "agent",  "seed", "trials",
      "status", "final_metric", "final",   "trials_to_criterion", "success"};
  ASSERT_GE(header.size(), want_head.size() + 5);
  EXPECT_EQ(std::vector<std::string>(header.begin(), header.begin() + 12), want_head);
  // The configuration: the env fields, then flat-q's, then mmrl's new ones.
  EXPECT_EQ(header[12], "catch_rule");
  EXPECT_NE(std::find(header.begin(), header.end(), "eta_f"), header.end());
  // Enums as the sweep files spell them; a field the agent lacks is empty.
  size_t row = 1;
  while (row < lines.size() && lines[row].find(",flat-q,") == std::string::npos) ++row;
  ASSERT_LT(row, lines.size());
  const std::vector<std::string> flat_q = absl::StrSplit(lines[row], ',');
  ASSERT_EQ(flat_q.size(), header.size());
  EXPECT_EQ(flat_q[4], "flat-q");
  EXPECT_EQ(flat_q[12], "simultaneous");
  const size_t eta_f = std::find(header.begin(), header.end(), "eta_f") - header.begin();
  EXPECT_EQ(flat_q[eta_f], "");
  // final is the run_summary view's, in the shortest exact form.
  const double view_final =
      std::stod(One("SELECT final FROM run_summary WHERE run_id = " + flat_q[0]));
  EXPECT_EQ(std::stod(flat_q[9]), view_final);
  EXPECT_EQ(flat_q[10], "");  // 50 trials: no full 200-trial epoch, never
  EXPECT_EQ(flat_q[7], "done");
}

// `mmrl run` of a configuration and seed the database holds runs nothing: one
// run per (configuration, seed), whichever way it was run.
TEST_F(CompareCliTest, RunOfAStoredConfigurationRunsNothing) {
  const std::string before = One("SELECT count(*) FROM runs");
  // The standalone pendulum run of SetUpTestSuite, again.
  const Result again = Cli({"run", "--experiment", "pendulum", "--agent", "actor-critic", "--seed",
                            "1", "--trials", "2", "--db", *db_, "--quiet"});
  EXPECT_EQ(again.code, kExitOk) << again.err;
  EXPECT_NE(again.out.find("has this configuration and seed already (done): nothing run"),
            std::string::npos)
      << again.out;
  // pair's flat-q seed 2, run by hand: the sweep's run, not a new one.
  const Result sweep_run = Cli({"run", "--experiment", "hunting", "--agent", "flat-q", "--seed",
                                "2", "--trials", "50", "--db", *db_, "--quiet"});
  EXPECT_EQ(sweep_run.code, kExitOk) << sweep_run.err;
  const std::string id =
      One("SELECT run_id FROM sweep_runs JOIN sweeps USING(sweep_id) WHERE name = 'pair' AND "
          "run_key = 'hunting/flat-q/trials=50/seed=2'");
  EXPECT_EQ(sweep_run.out.find("run " + id + " in "), 0u) << sweep_run.out;
  EXPECT_EQ(One("SELECT count(*) FROM runs"), before);
}

TEST_F(CompareCliTest, ExportsEveryTrialAsJsonLines) {
  const std::string out = Path("trials.jsonl");
  const Result r =
      Cli({"export", "--db", *db_, "--format", "jsonl", "--level", "trial", "--out", out});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const std::vector<std::string> lines = Lines(Read(out));
  EXPECT_EQ(std::to_string(lines.size()), One("SELECT count(*) FROM trials"));
  // pair's 8 runs, grid's 2 of its own (its other 2 are pair's), again's 1,
  // the pendulum's 2 trials.
  EXPECT_EQ(lines.size(), 11u * 50u + 2u);
  // One object a line, the run's columns, its configuration, the trial's.
  size_t row = 0;
  while (row < lines.size() && lines[row].find(R"("agent":"flat-q")") == std::string::npos) ++row;
  ASSERT_LT(row, lines.size());
  const std::string& line = lines[row];
  EXPECT_EQ(line.front(), '{');
  EXPECT_EQ(line.back(), '}');
  EXPECT_EQ(line.find(R"({"run_id":)"), 0u) << line;
  EXPECT_NE(line.find(R"("sweep":"pair")"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("catch_rule":"simultaneous")"), std::string::npos) << line;
  EXPECT_NE(line.find(R"("trial":1,"steps":)"), std::string::npos) << line;
  EXPECT_EQ(line.find("eta_f"), std::string::npos) << "flat-q has no eta_f: absent";
  EXPECT_EQ(line.find("upright_time"), std::string::npos) << "NULL for hunting: absent";
  EXPECT_NE(r.err.find("552 rows (12 runs"), std::string::npos) << r.err;
  // The pendulum run: no sweep (absent), its upright seconds, its own fields.
  const std::string& last = lines.back();
  EXPECT_EQ(last.find(R"("sweep")"), std::string::npos) << last;
  EXPECT_NE(last.find(R"("upright_time":)"), std::string::npos) << last;
  EXPECT_NE(last.find(R"("grid_theta":15)"), std::string::npos) << last;
  // Its trial_metrics as metric_<name> columns (the actor-critic's noise amplitude).
  EXPECT_NE(last.find(R"("metric_sigma":)"), std::string::npos) << last;
  EXPECT_EQ(line.find("metric_"), std::string::npos) << "hunting runs report none: " << line;
}

TEST_F(CompareCliTest, BadExportsExitTwoAndWriteNothing) {
  const std::string out = Path("bad.csv");
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"export", "--db", *db_, "--format", "xlsx", "--out", out},
           {"export", "--db", *db_, "--level", "module", "--out", out},
           {"export", "--db", *db_, "--sweep", "nope", "--out", out},
           {"export", "--db", Path("missing.db"), "--out", out},
           {"export", "--out", out},
       }) {
    const Result r = Cli(args);
    EXPECT_EQ(r.code, kExitUsage) << args[2] << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << args[2];
  }
  EXPECT_NE(
      Cli({"export", "--db", *db_, "--sweep", "nope"}).err.find("its sweeps: pair, grid, again"),
      std::string::npos);
  EXPECT_FALSE(fs::exists(Path("missing.db")));  // not created
  // An output that cannot be written: exit 1, no file, no temporary.
  const Result r = Cli({"export", "--db", *db_, "--out", Path("no/such/dir/x.csv")});
  EXPECT_EQ(r.code, kExitFailure);
  EXPECT_FALSE(fs::exists(Path("no")));
  for (const auto& e : fs::directory_iterator(*dir_)) {
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  }
}

TEST_F(CompareCliTest, DiffOfTwoRunsNamesTheFieldsThatDiffer) {
  const std::string flat_q = One("SELECT run_id FROM runs WHERE agent = 'flat-q' AND seed = 1");
  const std::string mmrl_key =
      One("SELECT run_key FROM runs r JOIN sweeps s USING (sweep_id) "
          "WHERE s.name = 'pair' AND agent = 'mmrl' AND seed = 1");
  const Result r = Cli({"diff", "--db", *db_, flat_q, mmrl_key, "--sweep", "pair"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("agent"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("flat-q"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("eta_f"), std::string::npos) << r.out;       // mmrl's only
  EXPECT_EQ(r.out.find("catch_rule"), std::string::npos) << r.out;  // the same env
  EXPECT_NE(r.out.find("provenance: the same build"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("one run each: no interval"), std::string::npos) << r.out;
  // Runs of two experiments: their final values are not compared.
  const std::string pendulum = One("SELECT run_id FROM runs WHERE experiment = 'pendulum'");
  const Result across = Cli({"diff", "--db", *db_, flat_q, pendulum});
  ASSERT_EQ(across.code, kExitOk) << across.err;
  EXPECT_NE(across.out.find("not compared (hunting steps against pendulum reward)"),
            std::string::npos)
      << across.out;
  EXPECT_NE(Cli({"diff", "--db", *db_, flat_q, pendulum, "--json"}).out.find(R"("final":null)"),
            std::string::npos);
  // A run key that two sweeps hold needs --sweep; an unknown run exits 2.
  const std::string shared = One("SELECT run_key FROM runs GROUP BY run_key HAVING count(*) > 1");
  ASSERT_FALSE(shared.empty());
  const Result ambiguous = Cli({"diff", "--db", *db_, shared, flat_q});
  EXPECT_EQ(ambiguous.code, kExitUsage);
  EXPECT_NE(ambiguous.err.find("give a run id or --sweep"), std::string::npos) << ambiguous.err;
  for (const std::string& unknown : {std::string("9999"), std::string("hunting/x/seed=1")}) {
    const Result bad = Cli({"diff", "--db", *db_, flat_q, unknown});
    EXPECT_EQ(bad.code, kExitUsage) << unknown;
    EXPECT_NE(bad.err.find("no run with"), std::string::npos) << bad.err;
  }
}

TEST_F(CompareCliTest, DiffOfTwoGroupsPairsTheirSeeds) {
  const Result r = Cli({"diff", "--db", *db_, "--sweep", "pair", "--a", "agent=mmrl", "--b",
                        "agent=flat-q", "--json"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find(R"("pairs":4)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("wilcoxon":{"p":)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("key":"agent","a":"mmrl","b":"flat-q")"), std::string::npos) << r.out;
  // The mean difference is that of the view's finals.
  const double a =
      std::stod(One("SELECT avg(final) FROM run_summary WHERE sweep = 'pair' AND agent = 'mmrl'"));
  const double b = std::stod(
      One("SELECT avg(final) FROM run_summary WHERE sweep = 'pair' AND agent = 'flat-q'"));
  const size_t at = r.out.find(R"("mean_difference":)");
  ASSERT_NE(at, std::string::npos);
  EXPECT_NEAR(std::stod(r.out.substr(at + 18)), a - b, 1e-9);
  const Result text =
      Cli({"diff", "--db", *db_, "--sweep", "pair", "--a", "agent=mmrl", "--b", "agent=flat-q"});
  ASSERT_EQ(text.code, kExitOk) << text.err;
  EXPECT_NE(text.out.find("4 seed pair(s)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("Student-t 95%"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("Wilcoxon signed-rank"), std::string::npos) << text.out;
  // Without --sweep, mmrl's default is planned by both sweeps for seeds 1-2
  // (eta_f=0.2 is its default): one run each, so counted once.
  const Result both =
      Cli({"diff", "--db", *db_, "--a", "agent=mmrl,eta_f=0.2", "--b", "agent=flat-q"});
  ASSERT_EQ(both.code, kExitOk) << both.err;
  EXPECT_EQ(both.out.find("(A: 2 run(s) repeat"), std::string::npos) << both.out;
  // (again's flat-q seed 1 differs from pair's only by a snapshot, which a
  // group's configuration leaves out: that one still repeats.)
  EXPECT_NE(both.out.find("(B: 1 run(s) repeat"), std::string::npos) << both.out;
  EXPECT_NE(both.out.find("4 seed pair(s)"), std::string::npos) << both.out;
  EXPECT_EQ(One("SELECT count(*) FROM sweep_runs JOIN sweeps USING(sweep_id) WHERE name = 'grid'"),
            "4");
  EXPECT_EQ(One("SELECT count(*) FROM runs WHERE agent = 'mmrl'"), "6");
}

TEST_F(CompareCliTest, DiffRefusesSelectorsThatAreNotOneConfiguration) {
  const Result several =
      Cli({"diff", "--db", *db_, "--sweep", "grid", "--a", "agent=mmrl", "--b", "agent=mmrl"});
  EXPECT_EQ(several.code, kExitUsage);
  EXPECT_NE(several.err.find("selects 2 configurations"), std::string::npos) << several.err;
  EXPECT_NE(several.err.find("eta_f (0.1, 0.2)"), std::string::npos) << several.err;
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"diff", "--db", *db_, "--a", "agent=cql", "--b", "agent=mmrl"},          // no run
           {"diff", "--db", *db_, "--a", "agent=mmrl,nope=1", "--b", "agent=mmrl"},  // no field
           {"diff", "--db", *db_, "--a", "agent=mmrl"},                              // no --b
           {"diff", "--db", *db_, "1"},                                              // one run
           {"diff", "--db", *db_, "--sweep", "nope", "1", "2"},
           {"diff", "--db", *db_, "--a", "agent=mmrl,trials=0", "--b", "agent=mmrl"},
           {"diff", "--db", *db_, "--a", "agent=mmrl,trials=51", "--b", "agent=mmrl"},
       }) {
    const Result r = Cli(args);
    EXPECT_EQ(r.code, kExitUsage) << args.back() << ": " << r.err << r.out;
  }
}

TEST_F(CompareCliTest, KeysListEveryFieldWithItsDefaultUnitAndMeaning) {
  const Result r = Cli({"keys", "--experiment", "pendulum", "--agent", "mlqc"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("pendulum/mlqc:"), std::string::npos);
  // tau: 0.75 s (B1), the task's control_cost 0.05 (the preset's).
  bool tau = false, cost = false;
  for (const std::string& line : Lines(r.out)) {
    if (line.find(" tau ") != std::string::npos && line.find("0.75") != std::string::npos &&
        line.find(" s ") != std::string::npos && line.find("eq 42") != std::string::npos)
      tau = true;
    if (line.find("control_cost") != std::string::npos && line.find("0.05") != std::string::npos)
      cost = true;
  }
  EXPECT_TRUE(tau) << r.out;
  EXPECT_TRUE(cost) << r.out;
  EXPECT_NE(r.out.find("[lms | nlms | rls | rls_forget]"), std::string::npos) << r.out;
  // Every agent: every key has a meaning and is accepted by --set with its default.
  const Result all = Cli({"keys"});
  ASSERT_EQ(all.code, kExitOk);
  for (const std::string& e : runner::KnownExperiments()) {
    for (const std::string& a : runner::KnownAgents(e)) {
      EXPECT_NE(all.out.find(e + "/" + a + ":"), std::string::npos);
      absl::StatusOr<std::vector<runner::KeyDoc>> keys = runner::KeyDocs(e, a);
      ASSERT_TRUE(keys.ok());
      std::set<std::string> names;
      for (const runner::KeyDoc& k : *keys) {
        EXPECT_FALSE(k.meaning.empty()) << e << "/" << a << " " << k.key << ": no comment";
        EXPECT_TRUE(names.insert(k.key).second) << e << "/" << a << ": " << k.key << " twice";
        absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec(e, a);
        EXPECT_TRUE(runner::ApplyOverride(&*spec, k.scope + "." + k.key, k.default_value).ok())
            << e << "/" << a << " " << k.key << "=" << k.default_value;
      }
    }
  }
  EXPECT_EQ(Cli({"keys", "--agent", "nope"}).code, kExitUsage);
  EXPECT_EQ(Cli({"keys", "--experiment", "chess"}).code, kExitUsage);
  // help run covers both experiments and points to keys.
  const Result help = Cli({"help", "run"});
  EXPECT_NE(help.out.find("--experiment pendulum --agent mlqc"), std::string::npos);
  EXPECT_NE(help.out.find("--experiment hunting --agent mmrl"), std::string::npos);
  EXPECT_NE(help.out.find("mmrl keys"), std::string::npos);
}

}  // namespace
}  // namespace mmrl::cli
