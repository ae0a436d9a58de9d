// The farm's `mmrl` commands, in-process: `local` (same results as
// `run-sweep`, resumes, refuses a changed sweep) and `query` (read-only).
#include <sqlite3.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "base/exit_codes.h"
#include "tests/client/cli_harness.h"

#include "client/cli.h"

namespace mmrl::cli {
namespace {

namespace fs = std::filesystem;

using test_support::Cli;
using test_support::Result;

// Every stored trial, module row and snapshot, keyed by run key, as text
// with full precision (quote() prints doubles exactly).
std::string Digest(const std::string& db) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  std::string all;
  for (const char* sql :
       {"SELECT r.run_key, t.trial, t.steps, quote(t.reward), t.terminated, t.condition FROM "
        "trials t JOIN runs r USING(run_id) ORDER BY 1, 2",
        "SELECT r.run_key, m.trial, m.module, quote(m.responsibility), quote(m.likelihood) FROM "
        "module_trials m JOIN runs r USING(run_id) ORDER BY 1, 2, 3",
        "SELECT r.run_key, s.trial, s.module, s.kind, s.data FROM snapshots s JOIN runs r "
        "USING(run_id) ORDER BY 1, 2, 3, 4",
        "SELECT r.run_key, w.first_trial, w.last_trial, w.module, w.condition, w.trials, "
        "quote(w.responsibility), quote(w.likelihood) FROM module_windows w JOIN runs r "
        "USING(run_id) ORDER BY 1, 3, 4, 5"}) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h, sql, -1, &st, nullptr), SQLITE_OK);
    while (sqlite3_step(st) == SQLITE_ROW) {
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        const unsigned char* t = sqlite3_column_text(st, c);
        all += t ? reinterpret_cast<const char*>(t) : "NULL";
        all += '|';
      }
      all += '\n';
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return all;
}

class FarmCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("farm_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    sweep_ = Path("s.json");
    std::ofstream(sweep_) << R"({"name": "small", "studies": [{"experiment": "hunting",
        "agents": [{"agent": "flat-q"}, {"agent": "cql"}, {"agent": "mmrl"}],
        "seeds": 2, "trials": 80, "snapshot_trials": [40]}]})";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
  std::string sweep_;
};

TEST_F(FarmCliTest, LocalEqualsRunSweepAndResumes) {
  const Result local =
      Cli({"local", sweep_, "--db", Path("local.db"), "--workers", "2", "--quiet"});
  ASSERT_EQ(local.code, 0) << local.err;
  EXPECT_NE(local.out.find("6/6 runs done"), std::string::npos) << local.out;
  EXPECT_NE(local.out.find("final mean steps"), std::string::npos) << local.out;
  // The last line: where the process's CPU went, by thread; the runs took some.
  const size_t cpu = local.out.rfind("\ncpu: runs ");
  ASSERT_NE(cpu, std::string::npos) << local.out;
  EXPECT_EQ(local.out.find('\n', cpu + 1), local.out.size() - 1) << local.out;
  EXPECT_GT(std::stod(local.out.substr(cpu + 11)), 0.0) << local.out;
  for (const char* part : {" s on 2 thread(s); writer ", "% of the runs'; WAL checkpoints ",
                           "; the rest of the farm (", "; process ", ", wall "}) {
    EXPECT_NE(local.out.find(part, cpu), std::string::npos) << part << "\n" << local.out;
  }
  const Result sweep = Cli({"run-sweep", sweep_, "--db", Path("in_process.db"), "--quiet"});
  ASSERT_EQ(sweep.code, 0) << sweep.err;
  const std::string digest = Digest(Path("local.db"));
  EXPECT_GT(digest.size(), 1000u);
  EXPECT_EQ(digest, Digest(Path("in_process.db")));

  // Again: nothing new is run or written.
  const Result again = Cli({"local", sweep_, "--db", Path("local.db"), "--quiet"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("already submitted"), std::string::npos);
  EXPECT_EQ(again.out.find("cpu: "), std::string::npos) << "nothing ran: " << again.out;
  EXPECT_EQ(Digest(Path("local.db")), digest);

  // A changed sweep under the same name: bad usage, nothing written.
  std::ofstream(Path("changed.json")) << R"({"name": "small", "studies": [{"experiment":
      "hunting", "agents": [{"agent": "flat-q"}], "seeds": 1, "trials": 80}]})";
  const Result changed = Cli({"local", Path("changed.json"), "--db", Path("local.db")});
  EXPECT_EQ(changed.code, kExitUsage);
  EXPECT_NE(changed.err.find("different specification"), std::string::npos) << changed.err;
  EXPECT_EQ(Digest(Path("local.db")), digest);
}

// Several sweeps in one `mmrl local`: one queue, the same rows as running them
// one after the other (a run both plan is run once), each summary in the
// order given; a bad or repeated file refuses them all before anything is written.
TEST_F(FarmCliTest, LocalRunsSeveralSweepsAsOneQueue) {
  const std::string other = Path("other.json");
  std::ofstream(other) << R"({"name": "other", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}, {"agent": "oracle-q"}], "seeds": 2, "trials": 80,
      "snapshot_trials": [40]}]})";
  const Result both =
      Cli({"local", sweep_, other, "--db", Path("both.db"), "--workers", "2", "--quiet"});
  ASSERT_EQ(both.code, 0) << both.err;
  const size_t small = both.out.find("\nsmall "), second = both.out.find("\nother ");
  ASSERT_NE(small, std::string::npos) << both.out;
  ASSERT_NE(second, std::string::npos) << both.out;
  EXPECT_LT(small, second) << both.out;
  EXPECT_NE(both.out.find("6/6 runs done", small), std::string::npos) << both.out;
  EXPECT_NE(both.out.find("4/4 runs done", second), std::string::npos) << both.out;
  const size_t cpu = both.out.find("\ncpu: runs ");
  ASSERT_NE(cpu, std::string::npos) << both.out;
  EXPECT_GT(cpu, second) << "after the summaries";
  EXPECT_EQ(cpu, both.out.rfind("\ncpu: runs ")) << "one cpu: line for both";

  ASSERT_EQ(Cli({"local", sweep_, "--db", Path("one_by_one.db"), "--quiet"}).code, 0);
  ASSERT_EQ(Cli({"local", other, "--db", Path("one_by_one.db"), "--quiet"}).code, 0);
  EXPECT_EQ(Digest(Path("both.db")), Digest(Path("one_by_one.db")));
  const Result runs = Cli({"query", "SELECT count(*) FROM runs", "--db", Path("both.db"), "--csv"});
  ASSERT_EQ(runs.code, 0) << runs.err;
  EXPECT_EQ(runs.out, "count(*)\n8\n");  // flat-q's 2 runs are both sweeps'

  std::ofstream(Path("bad.json")) << R"({"name": "bad", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "no-such-agent"}], "seeds": 1, "trials": 10}]})";
  for (const std::vector<std::string>& files :
       {std::vector<std::string>{sweep_, Path("bad.json")}, {sweep_, other, sweep_}}) {
    std::vector<std::string> argv = {"local"};
    argv.insert(argv.end(), files.begin(), files.end());
    argv.insert(argv.end(), {"--db", Path("refused.db"), "--quiet"});
    const Result refused = Cli(argv);
    EXPECT_EQ(refused.code, kExitUsage) << refused.out;
    EXPECT_FALSE(fs::exists(Path("refused.db"))) << "nothing written: " << refused.err;
  }
  EXPECT_EQ(Cli({"local", "--db", Path("refused.db")}).code, kExitUsage);

  // A later file that changes a stored sweep: refused before the earlier,
  // new one is recorded or run.
  std::ofstream(Path("third.json")) << R"({"name": "third", "studies": [{"experiment":
      "hunting", "agents": [{"agent": "cql"}], "seeds": 1, "trials": 40}]})";
  std::ofstream(Path("changed.json")) << R"({"name": "other", "studies": [{"experiment":
      "hunting", "agents": [{"agent": "flat-q"}], "seeds": 1, "trials": 80}]})";
  const std::string before = Digest(Path("both.db"));
  const Result changed =
      Cli({"local", Path("third.json"), Path("changed.json"), "--db", Path("both.db"), "--quiet"});
  EXPECT_EQ(changed.code, kExitUsage) << changed.out;
  EXPECT_NE(changed.err.find("different specification"), std::string::npos) << changed.err;
  const Result sweeps =
      Cli({"query", "SELECT count(*) FROM sweeps", "--db", Path("both.db"), "--csv"});
  EXPECT_EQ(sweeps.out, "count(*)\n2\n") << "nothing of 'third' recorded";
  EXPECT_EQ(Digest(Path("both.db")), before);
}

// A study's recording through the farm: the workers stream only the module
// rows it keeps and the final window's reduction, which the coordinator
// accepts and stores as run-sweep does; a changed recording is a changed sweep.
TEST_F(FarmCliTest, LocalStoresWhatTheRecordingKeepsAsRunSweepDoes) {
  const std::string recorded = Path("recorded.json");
  std::ofstream(recorded) << R"({"name": "rec", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "cql"}, {"agent": "mmrl"}], "seeds": 2, "trials": 80,
      "recording": {"module_trials": "EVERY", "every": 20}},
      {"experiment": "hunting", "agents": [{"agent": "mmrl", "set": {"eta_f": 0.2}}],
      "seeds": 1, "trials": 60, "recording": {"module_trials": "NONE"}}]})";
  const Result local =
      Cli({"local", recorded, "--db", Path("local.db"), "--workers", "2", "--quiet"});
  ASSERT_EQ(local.code, 0) << local.err;
  const Result sweep = Cli({"run-sweep", recorded, "--db", Path("in_process.db"), "--quiet"});
  ASSERT_EQ(sweep.code, 0) << sweep.err;
  EXPECT_EQ(Digest(Path("local.db")), Digest(Path("in_process.db")));
  const Result kept = Cli({"query",
                           "SELECT (SELECT count(*) || ',' || count(DISTINCT trial) || ',' || "
                           "min(trial) FROM module_trials) || ';' || (SELECT count(DISTINCT "
                           "run_id) || ',' || count(*) FROM module_windows)",
                           "--db", Path("local.db"), "--csv"});
  ASSERT_EQ(kept.code, 0) << kept.err;
  // 4 runs x 4 trials (20, 40, 60, 80) x 4 modules; 5 runs x 4 modules x 4 kinds.
  EXPECT_NE(kept.out.find("64,4,20;5,80"), std::string::npos) << kept.out;

  std::ofstream(Path("changed.json")) << R"({"name": "rec", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "cql"}, {"agent": "mmrl"}], "seeds": 2, "trials": 80},
      {"experiment": "hunting", "agents": [{"agent": "mmrl", "set": {"eta_f": 0.2}}],
      "seeds": 1, "trials": 60, "recording": {"module_trials": "NONE"}}]})";
  const Result changed = Cli({"local", Path("changed.json"), "--db", Path("local.db")});
  EXPECT_EQ(changed.code, kExitUsage);
  EXPECT_NE(changed.err.find("recording"), std::string::npos) << changed.err;
}

TEST_F(FarmCliTest, QueryPrintsCsvAndJsonAndRefusesWrites) {
  ASSERT_EQ(Cli({"local", sweep_, "--db", Path("q.db"), "--quiet"}).code, 0);
  Result r = Cli({"query", "SELECT agent, count(*) AS n FROM runs GROUP BY 1 ORDER BY 1", "--db",
                  Path("q.db"), "--csv"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "agent,n\ncql,2\nflat-q,2\nmmrl,2\n");
  r = Cli({"query", "SELECT 'a\"b' AS s, 1.5 AS x, NULL AS z", "--db", Path("q.db"), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "[\n{\"s\":\"a\\\"b\",\"x\":1.5,\"z\":null}\n]\n");
  for (const std::string sql :
       {"DELETE FROM trials", "UPDATE runs SET seed = 1", "SELECT 1; DELETE FROM trials",
        "CREATE TABLE x(y)", "PRAGMA user_version = 3", "ATTACH 'x.db' AS x", "VACUUM"}) {
    r = Cli({"query", sql, "--db", Path("q.db")});
    EXPECT_EQ(r.code, kExitUsage) << sql << ": " << r.out;
  }
  r = Cli({"query", "SELECT count(*) FROM trials", "--db", Path("q.db")});
  EXPECT_EQ(r.out, "count(*)\n480\n");
}

TEST_F(FarmCliTest, QueryJsonPrintsNonFiniteNumbersAsNull) {
  const std::string db = Path("empty.db");
  std::ofstream(db).close();  // an empty file is an empty SQLite database
  const Result r = Cli({"query", "SELECT 1e999 AS a, -1e999 AS b, 0.5 AS c", "--db", db, "--json"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(r.out, "[\n{\"a\":null,\"b\":null,\"c\":0.5}\n]\n");
}

TEST_F(FarmCliTest, QueryTsvEscapesTabsNewlinesAndBackslashes) {
  const std::string db = Path("empty.db");
  std::ofstream(db).close();
  const Result r = Cli({"query",
                        "SELECT 'a' || char(9) || 'b' || char(10) || 'c\\d' || char(13) AS "
                        "\"x\ty\", 2 AS n",
                        "--db", db});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(r.out, "x\\ty\tn\na\\tb\\nc\\\\d\\r\t2\n");
}

TEST_F(FarmCliTest, QueryOnAFileThatIsNotADatabaseFailsWithExitOne) {
  const std::string db = Path("garbage.db");
  std::ofstream(db) << std::string(4096, 'x');
  for (const std::string sql : {"SELECT count(*) FROM runs", "SELECT 1"}) {
    const Result r = Cli({"query", sql, "--db", db});
    EXPECT_EQ(r.code, kExitFailure) << sql << ": " << r.err;
    EXPECT_NE(r.err.find("not a database"), std::string::npos) << r.err;
  }
  // A bad statement on a good database stays bad usage.
  std::ofstream(Path("empty.db")).close();
  EXPECT_EQ(Cli({"query", "SELECT * FROM no_such_table", "--db", Path("empty.db")}).code,
            kExitUsage);
}

TEST_F(FarmCliTest, QueryPastItsTimeoutIsInterruptedWithExitOne) {
  // A long query holds its read transaction, and so the WAL, as long as it
  // runs: --timeout bounds it. This one never ends by itself.
  const std::string db = Path("empty.db");
  std::ofstream(db).close();
  const std::string forever =
      "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT max(x) FROM c";
  const Result r = Cli({"query", forever, "--db", db, "--timeout", "1"});
  EXPECT_EQ(r.code, kExitFailure) << r.err;
  EXPECT_NE(r.err.find("interrupted after 1 s (--timeout)"), std::string::npos) << r.err;
  for (const std::string bad : {"0", "86401", "soon"}) {
    EXPECT_EQ(Cli({"query", "SELECT 1", "--db", db, "--timeout", bad}).code, kExitUsage) << bad;
  }
  const Result quick = Cli({"query", "SELECT 1 AS one", "--db", db, "--timeout", "1"});
  EXPECT_EQ(quick.code, kExitOk) << quick.err;
  EXPECT_EQ(quick.out, "one\n1\n");
}

TEST_F(FarmCliTest, RunSweepAndLocalRefuseASweepPastMaxRunsPerSweep) {
  const std::string sweep = Path("six.json");
  std::ofstream(sweep) << R"({"name": "six", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}], "seeds": 6, "trials": 5}]})";
  for (const std::string command : {"local", "run-sweep"}) {
    const Result r =
        Cli({command, sweep, "--db", Path("never.db"), "--quiet", "--max-runs-per-sweep", "5"});
    EXPECT_EQ(r.code, kExitUsage) << command << ": " << r.err;
    EXPECT_NE(r.err.find("expands to 6 runs; the limit is 5"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(Path("never.db"))) << command;
    EXPECT_EQ(Cli({command, sweep, "--db", Path("never.db"), "--max-runs-per-sweep", "0"}).code,
              kExitUsage);
  }
  EXPECT_EQ(Cli({"run-sweep", sweep, "--db", Path("a.db"), "--max-runs-per-sweep", "6"}).code,
            kExitOk);
  EXPECT_EQ(
      Cli({"local", sweep, "--db", Path("b.db"), "--quiet", "--max-runs-per-sweep", "6"}).code,
      kExitOk);
}

TEST_F(FarmCliTest, SweepFilesOverOneMebibyteAreRefusedByLocalAndRunSweepAlike) {
  // A valid sweep, padded with whitespace past 1 MiB.
  std::string json = R"({"name": "big", "studies": [{"experiment": "hunting",
      "agents": [{"agent": "flat-q"}], "seeds": 1, "trials": 5}]})";
  json += std::string((1 << 20) + 1 - json.size(), ' ');
  const std::string big = Path("big.json");
  std::ofstream(big) << json;
  for (const std::string command : {"local", "run-sweep"}) {
    const Result r = Cli({command, big, "--db", Path("never.db"), "--quiet"});
    EXPECT_EQ(r.code, kExitUsage) << command << ": " << r.err;
    EXPECT_NE(r.err.find("1048576"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(Path("never.db"))) << command;
  }
  // One byte less is accepted by both.
  json.pop_back();
  std::ofstream(big) << json;
  EXPECT_EQ(Cli({"run-sweep", big, "--db", Path("a.db")}).code, kExitOk);
  EXPECT_EQ(Cli({"local", big, "--db", Path("b.db"), "--quiet"}).code, kExitOk);
}

TEST_F(FarmCliTest, CoordinatorAddressesOutOfRangeAreBadUsage) {
  for (const std::string address : {"127.0.0.1:70000", "127.0.0.1:", "127.0.0.1", "127.0.0.1:x"}) {
    const Result r = Cli({"status", "--coordinator", address});
    EXPECT_EQ(r.code, kExitUsage) << address << ": " << r.err;
    EXPECT_NE(r.err.find("--coordinator"), std::string::npos) << r.err;
  }
}

TEST_F(FarmCliTest, WorldWritableOrShortTokenFilesAreBadUsage) {
  const std::string token = Path("token");
  std::ofstream(token) << "0123456789abcdef-long-enough\n";
  ASSERT_EQ(chmod(token.c_str(), 0666), 0);
  Result r = Cli({"status", "--coordinator", "127.0.0.1:1", "--token-file", token});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
  EXPECT_NE(r.err.find("world-writable"), std::string::npos) << r.err;
  std::ofstream(token) << "short\n";
  ASSERT_EQ(chmod(token.c_str(), 0600), 0);
  r = Cli({"status", "--coordinator", "127.0.0.1:1", "--token-file", token});
  EXPECT_EQ(r.code, kExitUsage) << r.err;
}

}  // namespace
}  // namespace mmrl::cli
