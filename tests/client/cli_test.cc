// The `mmrl` command line, driven in-process: exit codes, messages, and that
// bad usage writes nothing.
#include "client/cli.h"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "tests/client/cli_harness.h"

namespace mmrl::cli {
namespace {

namespace fs = std::filesystem;

using test_support::Cli;
using test_support::Result;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  // Rows of a query, cells joined by '|'.
  static std::vector<std::string> Query(const std::string& db, const std::string& sql) {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    std::vector<std::string> rows;
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
    while (sqlite3_step(st) == SQLITE_ROW) {
      std::string row;
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        const unsigned char* text = sqlite3_column_text(st, c);
        if (c > 0) row.push_back('|');
        row.append(text ? reinterpret_cast<const char*>(text) : "NULL");
      }
      rows.push_back(row);
    }
    sqlite3_finalize(st);
    sqlite3_close(h);
    return rows;
  }
  fs::path dir_;
};

const char* kSmallSweep = R"({"name": "small", "studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}], "seeds": 3, "trials": 60}]})";

TEST_F(CliTest, HelpAndUsage) {
  EXPECT_EQ(Cli({}).code, kExitUsage);
  const Result help = Cli({"--help"});
  EXPECT_EQ(help.code, kExitOk);
  EXPECT_NE(help.out.find("run-sweep"), std::string::npos);
  for (const std::string cmd : {"run", "run-sweep", "optimum"}) {
    const Result r = Cli({cmd, "--help"});
    EXPECT_EQ(r.code, kExitOk) << cmd;
    EXPECT_NE(r.out.find("usage: mmrl " + cmd), std::string::npos) << r.out;
  }
  EXPECT_EQ(Cli({"help", "run"}).code, kExitOk);
  const Result unknown = Cli({"frobnicate"});
  EXPECT_EQ(unknown.code, kExitUsage);
  EXPECT_NE(unknown.err.find("unknown command 'frobnicate'"), std::string::npos);
}

// `mmrl --version` prints the build and the numerics fingerprint; `run` and
// `run-sweep` record each run's provenance (one row per run, the pool's threads).
TEST_F(CliTest, VersionAndTheLocalPathsRecordProvenance) {
  const Result version = Cli({"--version"});
  EXPECT_EQ(version.code, kExitOk);
  EXPECT_EQ(version.out.rfind("mmrl 0.", 0), 0u) << version.out;
  EXPECT_NE(version.out.find("numerics     "), std::string::npos) << version.out;
  EXPECT_NE(version.out.find("SQLite "), std::string::npos) << version.out;

  const std::string db = Path("p.db");
  ASSERT_EQ(Cli({"run", "--experiment", "hunting", "--agent", "flat-q", "--seed", "1", "--trials",
                 "5", "--db", db})
                .code,
            kExitOk);
  ASSERT_EQ(Cli({"run-sweep", Write("small.json", kSmallSweep), "--db", db, "--threads", "2"}).code,
            kExitOk);
  EXPECT_EQ(Query(db, "SELECT count(*) FROM provenance"), std::vector<std::string>{"7"});
  EXPECT_EQ(Query(db,
                  "SELECT r.sweep_id IS NULL, p.threads, p.attempt, count(*) FROM runs r "
                  "JOIN provenance p USING (run_id) GROUP BY 1, 2, 3 ORDER BY 1"),
            (std::vector<std::string>{"0|2|1|6", "1|1|1|1"}));
  // Every row names this build's fingerprint, as --version prints it.
  const std::vector<std::string> fingerprints =
      Query(db, "SELECT DISTINCT fingerprint FROM provenance");
  ASSERT_EQ(fingerprints.size(), 1u);
  EXPECT_NE(version.out.find("numerics     " + fingerprints[0]), std::string::npos);
}

// The version fence on the local paths: a sweep whose first run was executed
// by a build of other numerics (injected here into the store: a second build
// of mmrl would cost CI a second compile of core and runner) is not resumed
// by run-sweep or local: exit 2, naming both fingerprints, nothing written.
TEST_F(CliTest, RunSweepAndLocalRefuseToResumeASweepOfOtherNumerics) {
  const std::string db = Path("fence.db");
  const std::string sweep = Write("small.json", kSmallSweep);
  ASSERT_EQ(Cli({"run-sweep", sweep, "--db", db, "--threads", "2"}).code, kExitOk);
  // Same build: resuming is fine (nothing to do).
  EXPECT_EQ(Cli({"run-sweep", sweep, "--db", db}).code, kExitOk);
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h,
                           "UPDATE provenance SET fingerprint = 'ffffffffffffffff'; "
                           "DELETE FROM trials WHERE run_id = 6; DELETE FROM module_trials WHERE "
                           "run_id = 6; DELETE FROM snapshots WHERE run_id = 6; DELETE FROM "
                           "provenance WHERE run_id = 6; UPDATE runs SET status = 'pending' "
                           "WHERE run_id = 6",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(h);
  }
  for (const std::string command : {"run-sweep", "local"}) {
    const Result r = Cli({command, sweep, "--db", db});
    EXPECT_EQ(r.code, kExitUsage) << command << ": " << r.err;
    EXPECT_NE(r.err.find("sweep 'small' is bound to numerics fingerprint ffffffffffffffff"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("this mmrl has fingerprint "), std::string::npos) << r.err;
    EXPECT_EQ(Query(db, "SELECT status FROM runs WHERE run_id = 6"),
              std::vector<std::string>{"pending"});
  }
}

TEST_F(CliTest, BadRunArgumentsExitTwoAndWriteNothing) {
  const std::string db = Path("r.db");
  const std::vector<std::string> base = {"run",      "--experiment", "hunting", "--agent", "mmrl",
                                         "--trials", "20",           "--db",    db};
  struct Case {
    std::vector<std::string> extra;
    std::string message;
  } cases[] = {
      {{"--seed", "-3"}, "--seed must be an integer"},
      {{"--seed", "1x"}, "--seed must be an integer"},
      {{}, "--seed is required"},
      {{"--seed", "1", "--trials", "5"}, "given twice"},
      {{"--seed", "1", "--set", "eta_q=1"}, "unknown parameter 'eta_q'"},
      {{"--seed", "1", "--set", "eta_f"}, "--set needs key=value"},
      {{"--seed", "1", "--set", "eta_f=2"}, "eta_f must be in (0, 1]"},
      {{"--seed", "1", "--sed", "1"}, "unknown option '--sed'"},
      {{"--seed", "1", "--snapshot-trial", "21"}, "--snapshot-trial must be an integer in [1, 20]"},
      {{"--seed", "1", "extra"}, "unexpected argument 'extra'"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = base;
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    const Result r = Cli(args);
    EXPECT_EQ(r.code, kExitUsage) << c.message;
    EXPECT_NE(r.err.find(c.message), std::string::npos)
        << "expected '" << c.message << "' in " << r.err;
    EXPECT_FALSE(fs::exists(db)) << c.message << ": the database was created";
  }
  const Result agent = Cli({"run", "--experiment", "hunting", "--agent", "dqn", "--seed", "1",
                            "--trials", "5", "--db", db});
  EXPECT_EQ(agent.code, kExitUsage);
  EXPECT_NE(agent.err.find("known: flat-q, cql, mmrl"), std::string::npos) << agent.err;
  EXPECT_FALSE(fs::exists(db));
}

TEST_F(CliTest, RunRecordsOneCompleteRun) {
  const std::string db = Path("r.db");
  const Result r = Cli({"run", "--experiment", "hunting", "--agent", "mmrl", "--seed", "7",
                        "--trials", "50", "--db", db, "--set", "eta_f=0.1", "--quiet"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("mean steps over trials 41-50"), std::string::npos) << r.out;
  EXPECT_EQ(Query(db, "SELECT experiment, agent, seed, trials, status FROM runs"),
            std::vector<std::string>{"hunting|mmrl|7|50|done"});
  EXPECT_EQ(Query(db, "SELECT count(*), min(trial), max(trial) FROM trials"),
            std::vector<std::string>{"50|1|50"});
  EXPECT_EQ(Query(db, "SELECT count(*) FROM module_trials"), std::vector<std::string>{"200"});
  EXPECT_EQ(Query(db, "SELECT json_extract(config, '$.mmrl.eta_f') FROM runs"),
            std::vector<std::string>{"0.1"});
  // Steps are consistent with the rewards (+10 on the catch, -1 otherwise).
  EXPECT_EQ(Query(db,
                  "SELECT count(*) FROM trials WHERE reward != "
                  "CASE terminated WHEN 1 THEN 11 - steps ELSE -steps END"),
            std::vector<std::string>{"0"});
}

TEST_F(CliTest, RunSweepResumesGrowsAndRefusesAChangedSweep) {
  const std::string sweep = Write("small.json", kSmallSweep);
  const std::string db = Path("s.db");
  const Result first = Cli({"run-sweep", sweep, "--db", db, "--threads", "2", "--quiet"});
  ASSERT_EQ(first.code, kExitOk) << first.err;
  EXPECT_NE(first.out.find("6 runs (0 already done, 6 to run)"), std::string::npos) << first.out;
  EXPECT_EQ(Query(db, "SELECT count(*), sum(status = 'done') FROM runs"),
            std::vector<std::string>{"6|6"});
  const auto trials_before =
      Query(db, "SELECT run_id, trial, steps, reward FROM trials ORDER BY 1, 2");
  ASSERT_EQ(trials_before.size(), 360u);

  // The last line: where the CPU of the runs went (worker/executor.h BatchCpu).
  const size_t cpu = first.out.rfind("\ncpu: runs ");
  ASSERT_NE(cpu, std::string::npos) << first.out;
  EXPECT_EQ(first.out.find('\n', cpu + 1), first.out.size() - 1) << first.out;
  for (const char* part : {" on 2 thread(s); writer ", "% of the runs' (storing ",
                           "WAL checkpoints ", "; claims ", "; wall of the runs "}) {
    EXPECT_NE(first.out.find(part, cpu), std::string::npos) << part << "\n" << first.out;
  }

  const Result again = Cli({"run-sweep", sweep, "--db", db, "--quiet"});
  ASSERT_EQ(again.code, kExitOk) << again.err;
  EXPECT_NE(again.out.find("6 runs (6 already done, 0 to run)"), std::string::npos) << again.out;
  EXPECT_EQ(again.out.find("cpu: "), std::string::npos) << "nothing ran: " << again.out;
  EXPECT_EQ(Query(db, "SELECT run_id, trial, steps, reward FROM trials ORDER BY 1, 2"),
            trials_before);

  // More seeds grow the sweep: only the new seed's runs run, the others stay.
  std::string grown = kSmallSweep;
  grown.replace(grown.find("\"seeds\": 3"), 10, "\"seeds\": 4");
  const Result more = Cli({"run-sweep", Write("grown.json", grown), "--db", db, "--quiet"});
  ASSERT_EQ(more.code, kExitOk) << more.err;
  EXPECT_NE(more.out.find("8 runs (6 already done, 2 to run; 2 added to the stored sweep)"),
            std::string::npos)
      << more.out;
  EXPECT_EQ(Query(db, "SELECT count(*), sum(status = 'done') FROM runs"),
            std::vector<std::string>{"8|8"});
  EXPECT_EQ(Query(db,
                  "SELECT run_id, trial, steps, reward FROM trials WHERE run_id <= 6 "
                  "ORDER BY 1, 2"),
            trials_before);
  // Any other change is refused, naming the field; nothing is written.
  std::string changed = grown;
  changed.replace(changed.find("\"trials\": 60"), 12, "\"trials\": 61");
  const Result refused = Cli({"run-sweep", Write("changed.json", changed), "--db", db, "--quiet"});
  EXPECT_EQ(refused.code, kExitUsage);
  EXPECT_NE(refused.err.find("different specification: studies[0].trials: 60 -> 61"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(Query(db, "SELECT count(*) FROM runs"), std::vector<std::string>{"8"});
}

// A hash of the bytes of a database file and of its -wal (a missing or empty
// -wal, which a reader may leave behind, counts as none).
size_t FileBytes(const std::string& db) {
  std::string bytes;
  for (const std::string& p : {db, db + "-wal"}) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream text;
    if (in) text << in.rdbuf();
    bytes += text.str();
    bytes += '|';
  }
  return std::hash<std::string>()(bytes);
}

// --dry-run (run-sweep and local) prints the plan's difference against the
// stored sweep and writes nothing: a missing database is not created, a
// stored one keeps its bytes; a changed sweep is refused (exit 2) the same way.
TEST_F(CliTest, DryRunPrintsThePlanDifferenceAndWritesNothing) {
  const std::string sweep = Write("small.json", kSmallSweep);
  const std::string db = Path("dry.db");
  const Result fresh = Cli({"run-sweep", sweep, "--db", db, "--dry-run"});
  ASSERT_EQ(fresh.code, kExitOk) << fresh.err;
  EXPECT_EQ(fresh.out,
            "sweep small: new, 6 run(s) to add\n"
            "  + studies[0] (hunting) hunting/flat-q/trials=60: seeds 1-3 (3 runs)\n"
            "  + studies[0] (hunting) hunting/mmrl/trials=60: seeds 1-3 (3 runs)\n"
            "dry run: nothing was written to " +
                db + "\n");
  EXPECT_FALSE(fs::exists(db));
  ASSERT_EQ(Cli({"run-sweep", sweep, "--db", db, "--threads", "2", "--quiet"}).code, kExitOk);
  const size_t bytes = FileBytes(db);
  std::string grown = kSmallSweep;
  grown.replace(grown.find("\"seeds\": 3"), 10, "\"seeds\": 5");
  const std::string grown_file = Write("grown.json", grown);
  for (const char* command : {"run-sweep", "local"}) {
    const Result dry = Cli({command, grown_file, "--db", db, "--dry-run"});
    ASSERT_EQ(dry.code, kExitOk) << command << ": " << dry.err;
    EXPECT_NE(dry.out.find("sweep small: grows by 4 run(s); 6 stored run(s) kept (6 done, 0 not "
                           "done)\n  + studies[0] (hunting) hunting/flat-q/trials=60: seeds 4-5 "
                           "(2 runs)\n"),
              std::string::npos)
        << command << ": " << dry.out;
  }
  std::string changed = grown;
  changed.replace(changed.find("\"trials\": 60"), 12, "\"trials\": 61");
  const Result refused = Cli({"local", Write("changed.json", changed), "--db", db, "--dry-run"});
  EXPECT_EQ(refused.code, kExitUsage);
  EXPECT_NE(refused.err.find("different specification: studies[0].trials: 60 -> 61"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(FileBytes(db), bytes);
  EXPECT_EQ(Query(db, "SELECT count(*) FROM runs"), std::vector<std::string>{"6"});
}

// resume / retry on a database (--db): the runs taken are pending again with
// their earlier state in `retries`, and a re-run runs just them; refusals
// (unknown sweep, nothing to take, a missing database) exit 2 and write nothing.
TEST_F(CliTest, ResumeAndRetryOnADatabaseRequeueAndKeepTheEarlierState) {
  const std::string sweep = Write("small.json", kSmallSweep);
  const std::string db = Path("rr.db");
  EXPECT_EQ(Cli({"resume", "small", "--db", db}).code, kExitUsage);
  EXPECT_FALSE(fs::exists(db));
  ASSERT_EQ(Cli({"run-sweep", sweep, "--db", db, "--threads", "2", "--quiet"}).code, kExitOk);
  // Two runs as a farm leaves them: one failed, one cancelled.
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    ASSERT_EQ(
        sqlite3_exec(h,
                     "DELETE FROM trials WHERE run_id IN (1, 2); "
                     "DELETE FROM module_trials WHERE run_id IN (1, 2); "
                     "DELETE FROM snapshots WHERE run_id IN (1, 2); "
                     "DELETE FROM trial_metrics WHERE run_id IN (1, 2); "
                     "DELETE FROM module_metrics WHERE run_id IN (1, 2); "
                     "DELETE FROM provenance WHERE run_id IN (1, 2); "
                     "UPDATE runs SET status = 'failed', error = 'boom', attempts = 3 "
                     "WHERE run_id = 1; UPDATE runs SET status = 'cancelled' WHERE run_id = 2",
                     nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(h);
  }
  const size_t bytes = FileBytes(db);
  const Result unknown = Cli({"retry", "nope", "--db", db});
  EXPECT_EQ(unknown.code, kExitUsage);
  EXPECT_NE(unknown.err.find("no sweep named 'nope'"), std::string::npos) << unknown.err;
  EXPECT_EQ(Cli({"retry", "small"}).code, kExitUsage);  // neither --db nor --coordinator
  EXPECT_EQ(FileBytes(db), bytes);

  const Result retried = Cli({"retry", "small", "--failed", "--db", db});
  ASSERT_EQ(retried.code, kExitOk) << retried.err;
  EXPECT_NE(retried.out.find("sweep small: 1 run(s) queued again"), std::string::npos)
      << retried.out;
  EXPECT_EQ(Query(db, "SELECT run_id, status, attempts, error FROM retries"),
            std::vector<std::string>{"1|failed|3|boom"});
  const Result resumed = Cli({"resume", "small", "--db", db});
  ASSERT_EQ(resumed.code, kExitOk) << resumed.err;
  EXPECT_EQ(Query(db, "SELECT run_id, command, status FROM retries WHERE run_id = 2"),
            std::vector<std::string>{"2|resume|cancelled"});
  const Result nothing = Cli({"resume", "small", "--db", db});
  EXPECT_EQ(nothing.code, kExitUsage);
  EXPECT_NE(nothing.err.find("is not cancelled"), std::string::npos) << nothing.err;

  const Result rerun = Cli({"run-sweep", sweep, "--db", db, "--quiet"});
  ASSERT_EQ(rerun.code, kExitOk) << rerun.err;
  EXPECT_NE(rerun.out.find("6 runs (4 already done, 2 to run)"), std::string::npos) << rerun.out;
  EXPECT_EQ(Query(db, "SELECT run_id, attempt FROM provenance WHERE run_id <= 2 ORDER BY 1"),
            (std::vector<std::string>{"1|4", "2|1"}));
}

TEST_F(CliTest, RunSweepGivesTheSameTrialsForAnyThreadCountAndAsRun) {
  const std::string sweep = Write("small.json", kSmallSweep);
  const Result one_thread =
      Cli({"run-sweep", sweep, "--db", Path("one.db"), "--threads", "1", "--quiet"});
  ASSERT_EQ(one_thread.code, kExitOk) << one_thread.err;
  const Result two_threads =
      Cli({"run-sweep", sweep, "--db", Path("two.db"), "--threads", "2", "--quiet"});
  ASSERT_EQ(two_threads.code, kExitOk) << two_threads.err;
  // The summary (after the plan's line, up to the last line's CPU times) is
  // summed in run id order, not in the order the runs finished: the same text
  // for any thread count.
  auto summary = [](const std::string& out) {
    const size_t start = out.find('\n') + 1;
    return out.substr(start, out.rfind("cpu: runs ") - start);
  };
  EXPECT_EQ(summary(two_threads.out), summary(one_thread.out));
  const std::string q =
      "SELECT r.run_key, t.trial, t.steps, t.reward, t.condition FROM trials t JOIN runs r USING "
      "(run_id) "
      "ORDER BY r.run_key, t.trial";
  const auto one = Query(Path("one.db"), q);
  EXPECT_EQ(one.size(), 360u);
  EXPECT_EQ(one, Query(Path("two.db"), q));
  // `mmrl run` with the same agent and seed gives the same trials.
  ASSERT_EQ(Cli({"run", "--experiment", "hunting", "--agent", "mmrl", "--seed", "2", "--trials",
                 "60", "--db", Path("run.db"), "--quiet"})
                .code,
            kExitOk);
  const std::string q2 =
      "SELECT t.trial, t.steps, t.reward FROM trials t JOIN runs r USING (run_id) "
      "WHERE r.agent = 'mmrl' AND r.seed = 2 ORDER BY t.trial";
  EXPECT_EQ(Query(Path("run.db"), q2), Query(Path("one.db"), q2));
  EXPECT_EQ(
      Query(Path("run.db"),
            "SELECT module, responsibility, likelihood FROM module_trials ORDER BY trial, module"),
      Query(Path("one.db"),
            "SELECT module, responsibility, likelihood FROM module_trials m JOIN runs r "
            "USING (run_id) WHERE r.agent = 'mmrl' AND r.seed = 2 ORDER BY trial, module"));
}

TEST_F(CliTest, BadSweepFilesExitTwoAndWriteNothing) {
  const std::string db = Path("s.db");
  struct Case {
    std::string json, message;
  } cases[] = {
      {"{\"name\": \"x\", ", "not a valid sweep"},
      {R"({"name": "x", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}], "seeds": -1, "trials": 5}]})",
       "studies[0].seeds"},
      {R"({"name": "x", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}], "seeds": 1, "trials": 5, "colour": 1}]})",
       "colour"},
  };
  for (const Case& c : cases) {
    const Result r = Cli({"run-sweep", Write("bad.json", c.json), "--db", db});
    EXPECT_EQ(r.code, kExitUsage);
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(db));
  }
  EXPECT_EQ(Cli({"run-sweep", Path("missing.json"), "--db", db}).code, kExitUsage);
  EXPECT_EQ(Cli({"run-sweep", "--db", db}).code, kExitUsage);
  EXPECT_EQ(Cli({"run-sweep", Write("ok.json", kSmallSweep), "--db", db, "--threads", "0"}).code,
            kExitUsage);
  EXPECT_FALSE(fs::exists(db));
}

TEST_F(CliTest, ADatabaseThatIsNotSqliteFailsWithExitOne) {
  const std::string db = Write("garbage.db", std::string(4096, 'x'));
  const Result r = Cli({"run", "--experiment", "hunting", "--agent", "flat-q", "--seed", "1",
                        "--trials", "5", "--db", db, "--quiet"});
  EXPECT_EQ(r.code, kExitFailure);
  EXPECT_NE(r.err.find(db), std::string::npos) << r.err;
}

TEST_F(CliTest, OptimumPrintsTheDynamicProgrammingValue) {
  const Result r = Cli({"optimum"});
  ASSERT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("expected minimal steps: 3.0417"), std::string::npos) << r.out;  // 146/48
  const Result hf = Cli({"optimum", "--set", "catch_rule=hunter_first"});
  EXPECT_NE(hf.out.find("expected minimal steps: 3.1250"), std::string::npos) << hf.out;  // 150/48
  EXPECT_EQ(Cli({"optimum", "--set", "catch_rule=sideways"}).code, kExitUsage);
}

TEST_F(CliTest, PendulumOptimumResolvesTheAgentsTaskAndReportsConvergence) {
  // A 1-s trial from the default start distribution: cheap, and J is bounded by
  // the top's reward (1 per second) and the bottom's (-1).
  const Result r =
      Cli({"optimum", "--experiment", "pendulum", "--set", "trial_time=1", "--tolerance", "0.5"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("{m=1, l=1}, 1 s trials, R = 0.05"), std::string::npos) << r.out;  // b1
  EXPECT_NE(r.out.find(": converged"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("m=0.2"), std::string::npos) << "one parameter set without a switch";
  const Result paper = Cli({"optimum", "--experiment", "pendulum", "--set", "preset=paper", "--set",
                            "trial_time=1", "--set", "switch_trial=50", "--tolerance", "0.5"});
  ASSERT_EQ(paper.code, kExitOk) << paper.err;
  EXPECT_NE(paper.out.find("R = 0.1,"), std::string::npos) << paper.out;
  EXPECT_NE(paper.out.find("{m=0.2, l=10}"), std::string::npos) << paper.out;
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"optimum", "--experiment", "cartpole"},
        {"optimum", "--experiment", "pendulum", "--tolerance", "0"},
        {"optimum", "--experiment", "pendulum", "--agent", "cql"},
        {"optimum", "--experiment", "pendulum", "--set", "trial_time=-1"}}) {
    const Result b = Cli(bad);
    EXPECT_EQ(b.code, kExitUsage) << b.out;
    EXPECT_NE(b.err.find("mmrl optimum: "), std::string::npos) << b.err;
  }
}

}  // namespace
}  // namespace mmrl::cli
