// Tests of the SQLite results store (server/store/results_store.h). What the
// store wrote is read back through separate raw sqlite3 connections, never
// through the store itself, so a bug in the store cannot hide in its reader.
#include "server/store/results_store.h"

#include <sqlite3.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "base/file.h"
#include "gtest/gtest.h"
#include "server/store/schema.h"
#include "server/store/sqlite.h"
#include "server/store/wal_checkpointer.h"

namespace mmrl::store {
namespace {

uint64_t Bits(double d) { return std::bit_cast<uint64_t>(d); }

// A raw sqlite3 connection for checking what the store wrote.
class RawDb {
 public:
  explicit RawDb(const std::string& path, int flags = SQLITE_OPEN_READWRITE) {
    const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
    EXPECT_EQ(rc, SQLITE_OK) << "open " << path << ": " << sqlite3_errmsg(db_);
  }
  ~RawDb() { sqlite3_close(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;

  sqlite3* get() const { return db_; }

  // Runs statements; returns the SQLite result code.
  int Exec(const std::string& sql) {
    char* error = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
    if (error != nullptr) last_error_ = error;
    sqlite3_free(error);
    return rc;
  }
  const std::string& last_error() const { return last_error_; }

  // Calls f(stmt) for every row of `sql`; returns the final result code.
  template <typename F>
  int ForEachRow(const std::string& sql, F f) {
    sqlite3_stmt* stmt = nullptr;
    int rc = sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr);
    if (rc != SQLITE_OK) {
      ADD_FAILURE() << "prepare '" << sql << "': " << sqlite3_errmsg(db_);
      return rc;
    }
    while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) f(stmt);
    sqlite3_finalize(stmt);
    return rc;
  }

  int64_t Int(const std::string& sql) {
    int64_t value = -1;
    const int rc = ForEachRow(sql, [&](sqlite3_stmt* s) { value = sqlite3_column_int64(s, 0); });
    EXPECT_EQ(rc, SQLITE_DONE) << sql << ": " << sqlite3_errmsg(db_);
    return value;
  }

  std::string Text(const std::string& sql) {
    std::string value = "<no row>";
    const int rc = ForEachRow(sql, [&](sqlite3_stmt* s) { value = ColumnText(s, 0); });
    EXPECT_EQ(rc, SQLITE_DONE) << sql << ": " << sqlite3_errmsg(db_);
    return value;
  }

  static std::string ColumnText(sqlite3_stmt* s, int col) {
    const unsigned char* text = sqlite3_column_text(s, col);
    return text == nullptr ? "<null>" : reinterpret_cast<const char*>(text);
  }

 private:
  sqlite3* db_ = nullptr;
  std::string last_error_;
};

PlannedRun Plan(const std::string& key, int trials, uint64_t seed = 7) {
  PlannedRun plan;
  plan.run_key = key;
  plan.experiment = "hunting";
  plan.agent = "mmrl";
  plan.seed = seed;
  plan.trials = trials;
  // A configuration of its own per key and seed: the store keeps one run per
  // configuration (runs.identity), as a real resolved RunSpec differs by arm.
  plan.config_json =
      absl::StrCat(R"({"agent":"mmrl","modules":4,"arm":")", key, R"(","seed":)", seed, "}");
  return plan;
}

// A deterministic result with fractional values that do not print exactly.
RunResult Result(int64_t run_id, int trials, int modules) {
  RunResult result;
  result.run_id = run_id;
  for (int t = 1; t <= trials; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = 3 * t + static_cast<int>(run_id);
    m.reward = 0.1 * t + 0.2 / (run_id + 1);
    m.terminated = t % 2 == 0;
    m.condition = t % 4;
    for (int i = 0; i < modules; ++i) {
      m.responsibility.push_back(1.0 / (i + 3) + t * 1e-3);
      m.likelihood.push_back(std::exp(-0.1 * (i + t)));
    }
    result.trials.push_back(m);
  }
  for (int i = 0; i < modules; ++i) {
    result.snapshots.push_back({trials, i, "value", {1.0 / 3.0, -2.5, 0.1 * i}});
  }
  return result;
}

// The schema steps exactly as versions 1 and 2 shipped them (never edit these:
// they are what databases in the field were created with).
constexpr char kShippedV1[] = R"sql(
CREATE TABLE sweeps(
  sweep_id   INTEGER PRIMARY KEY,
  name       TEXT UNIQUE NOT NULL,
  spec       TEXT NOT NULL,  -- the sweep, JSON
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE runs(
  run_id      INTEGER PRIMARY KEY,
  sweep_id    INTEGER NULL REFERENCES sweeps(sweep_id),  -- NULL: a standalone `mmrl run`
  run_key     TEXT NOT NULL,
  experiment  TEXT NOT NULL,
  agent       TEXT NOT NULL,
  seed        INTEGER NOT NULL CHECK(seed >= 0),
  trials      INTEGER NOT NULL CHECK(trials >= 1),  -- requested
  config      TEXT NOT NULL,  -- resolved RunSpec, JSON
  status      TEXT NOT NULL
              CHECK(status IN ('pending', 'running', 'done', 'failed', 'cancelled')),
  error       TEXT,
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  finished_at TEXT,
  UNIQUE(sweep_id, run_key)
);
CREATE INDEX runs_by_sweep_status ON runs(sweep_id, status);
CREATE TABLE trials(
  run_id     INTEGER NOT NULL,
  trial      INTEGER NOT NULL,  -- 1-based
  steps      INTEGER NOT NULL,
  reward     REAL,              -- NULL if it was NaN
  terminated INTEGER NOT NULL CHECK(terminated IN (0, 1)),
  condition  INTEGER NOT NULL,
  PRIMARY KEY(run_id, trial),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
CREATE TABLE module_trials(
  run_id         INTEGER NOT NULL,
  trial          INTEGER NOT NULL,
  module         INTEGER NOT NULL,  -- 0-based
  responsibility REAL,
  likelihood     REAL,              -- NULL when the agent reports none
  PRIMARY KEY(run_id, trial, module),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
CREATE TABLE snapshots(
  run_id INTEGER NOT NULL,
  trial  INTEGER NOT NULL,
  module INTEGER NOT NULL,
  kind   TEXT NOT NULL,
  data   TEXT NOT NULL,  -- JSON array of numbers ("%.17g"), null for a non-finite value
  PRIMARY KEY(run_id, trial, module, kind),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
)sql";
constexpr char kShippedV2[] = R"sql(
ALTER TABLE runs ADD COLUMN lease_epoch INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
)sql";
// What version 3 added, as it shipped (a v3 store's .schema).
constexpr char kShippedV3[] = R"sql(
ALTER TABLE trials ADD COLUMN upright_time REAL;
CREATE TABLE trial_metrics(
  run_id INTEGER NOT NULL,
  trial INTEGER NOT NULL,
  name TEXT NOT NULL,
  value REAL,
  PRIMARY KEY(run_id, trial, name),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
CREATE TABLE module_metrics(
  run_id INTEGER NOT NULL,
  trial INTEGER NOT NULL,
  module INTEGER NOT NULL,
  name TEXT NOT NULL,
  value REAL,
  PRIMARY KEY(run_id, trial, module, name),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
CREATE TABLE traces(
  run_id INTEGER NOT NULL,
  trial INTEGER NOT NULL,
  columns TEXT NOT NULL,
  data TEXT NOT NULL,
  PRIMARY KEY(run_id, trial),
  FOREIGN KEY(run_id) REFERENCES runs(run_id)
) WITHOUT ROWID;
)sql";

class ResultsStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("mmrl_results_store_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "results.db").string();
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }

  std::unique_ptr<ResultsStore> OpenStore() {
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    if (!store.ok()) {
      ADD_FAILURE() << "Open(" << path_ << "): " << store.status();
      return nullptr;
    }
    return std::move(*store);
  }

  // A sweep "s" with runs "a" (trials_a trials), "b", "c" (2 trials each).
  int64_t MakeSweep(ResultsStore& store, int trials_a = 2) {
    const std::vector<PlannedRun> runs = {Plan("a", trials_a), Plan("b", 2), Plan("c", 2)};
    absl::StatusOr<int64_t> id = store.EnsureSweep("s", R"({"sweep":1})", runs);
    EXPECT_TRUE(id.ok()) << id.status();
    return id.ok() ? *id : -1;
  }

  int64_t RunId(RawDb& raw, const std::string& key) {
    return raw.Int("SELECT run_id FROM runs WHERE run_key = '" + key + "'");
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(ResultsStoreTest, OpenCreatesTheCurrentSchema) {
  ASSERT_NE(OpenStore(), nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  std::set<std::string> tables;
  raw.ForEachRow("SELECT name FROM sqlite_schema WHERE type = 'table'",
                 [&](sqlite3_stmt* s) { tables.insert(RawDb::ColumnText(s, 0)); });
  EXPECT_EQ(tables,
            (std::set<std::string>{"module_metrics", "module_trials", "module_windows",
                                   "provenance", "retries", "runs", "snapshots", "sweep_runs",
                                   "sweeps", "traces", "trial_epochs", "trial_metrics", "trials"}));
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sqlite_schema WHERE type = 'index' AND "
                    "name = 'runs_by_sweep_status'"),
            1);
  EXPECT_EQ(raw.Text("SELECT group_concat(name) FROM pragma_index_info('runs_by_sweep_status')"),
            "sweep_id,status");
  EXPECT_EQ(raw.Text("SELECT group_concat(name) FROM pragma_index_info('runs_by_identity')"),
            "identity");
  EXPECT_EQ(raw.Int("SELECT \"unique\" FROM pragma_index_list('runs') WHERE name = "
                    "'runs_by_identity'"),
            1);
  for (const std::string table :
       {"trials", "module_trials", "snapshots", "trial_metrics", "module_metrics", "traces",
        "provenance", "retries", "module_windows", "trial_epochs"}) {
    EXPECT_EQ(
        raw.Text("SELECT \"table\" || '.' || \"to\" FROM pragma_foreign_key_list('" + table + "')"),
        "runs.run_id")
        << table;
  }
  EXPECT_EQ(raw.Text("SELECT \"table\" FROM pragma_foreign_key_list('runs')"), "sweeps");
  EXPECT_EQ(raw.Text("SELECT group_concat(t, ' ') FROM (SELECT \"table\" || '.' || \"to\" AS t "
                     "FROM pragma_foreign_key_list('sweep_runs') ORDER BY t)"),
            "runs.run_id sweeps.sweep_id");
  // The status CHECK constraint is in the schema.
  EXPECT_EQ(raw.Exec("INSERT INTO runs(run_key, experiment, agent, seed, trials, config, status) "
                     "VALUES('k', 'hunting', 'mmrl', 1, 1, '{}', 'bogus')"),
            SQLITE_CONSTRAINT);

  // Reopening an up-to-date database changes nothing.
  ASSERT_NE(OpenStore(), nullptr);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sqlite_schema WHERE type = 'table'"), 13);
}

TEST_F(ResultsStoreTest, MigratesAVersion1Database) {
  // A database as version 1 created it, with one trial row.
  {
    RawDb raw(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    ASSERT_EQ(raw.Exec(std::string(kShippedV1) +
                       "INSERT INTO trials VALUES(1, 1, 5, 1.0, 0, 0); PRAGMA user_version = 1"),
              SQLITE_OK)
        << raw.last_error();
  }
  ASSERT_NE(OpenStore(), nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials WHERE upright_time IS NULL"), 1);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sqlite_schema WHERE name = 'traces'"), 1);
}

// Every table and index of a database with each table's columns, keys,
// foreign keys and indexes (PRAGMA table_info, index_list, index_info,
// foreign_key_list), one line each.
std::vector<std::string> DescribeSchema(RawDb& raw) {
  std::vector<std::string> lines;
  std::vector<std::string> tables;
  raw.ForEachRow(
      "SELECT type, name, tbl_name FROM sqlite_schema ORDER BY type, name", [&](sqlite3_stmt* s) {
        lines.push_back(absl::StrCat(RawDb::ColumnText(s, 0), " ", RawDb::ColumnText(s, 1), " on ",
                                     RawDb::ColumnText(s, 2)));
        if (RawDb::ColumnText(s, 0) == "table") tables.push_back(RawDb::ColumnText(s, 1));
      });
  for (const std::string& t : tables) {
    raw.ForEachRow("SELECT cid, name, type, \"notnull\", dflt_value, pk FROM pragma_table_info('" +
                       t + "') ORDER BY cid",
                   [&](sqlite3_stmt* s) {
                     std::string line = t + " column";
                     for (int c = 0; c < 6; ++c)
                       absl::StrAppend(&line, " ", RawDb::ColumnText(s, c));
                     lines.push_back(line);
                   });
    raw.ForEachRow("SELECT \"table\", \"from\", \"to\" FROM pragma_foreign_key_list('" + t + "')",
                   [&](sqlite3_stmt* s) {
                     lines.push_back(absl::StrCat(t, " references ", RawDb::ColumnText(s, 0), "(",
                                                  RawDb::ColumnText(s, 2), ") from ",
                                                  RawDb::ColumnText(s, 1)));
                   });
    raw.ForEachRow(
        "SELECT l.origin, l.\"unique\", (SELECT group_concat(name) FROM pragma_index_info(l.name)) "
        "FROM pragma_index_list('" +
            t + "') l ORDER BY 3",
        [&](sqlite3_stmt* s) {
          lines.push_back(absl::StrCat(t, " index ", RawDb::ColumnText(s, 0), " unique=",
                                       RawDb::ColumnText(s, 1), " on ", RawDb::ColumnText(s, 2)));
        });
    raw.ForEachRow("SELECT \"wr\" FROM pragma_table_list('" + t + "')", [&](sqlite3_stmt* s) {
      lines.push_back(absl::StrCat(t, " without_rowid=", RawDb::ColumnText(s, 0)));
    });
  }
  return lines;
}

TEST_F(ResultsStoreTest, DatabasesOfVersions1To3MigrateToTheTablesOfAFreshOne) {
  ASSERT_NE(OpenStore(), nullptr);
  std::vector<std::string> fresh;
  {
    RawDb raw(path_);
    fresh = DescribeSchema(raw);
  }
  ASSERT_GT(fresh.size(), 60u);
  for (const int version : {1, 2, 3}) {
    const std::string path = (dir_ / absl::StrCat("v", version, ".db")).string();
    {
      RawDb raw(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
      std::string sql = kShippedV1;
      if (version >= 2) sql += kShippedV2;
      if (version >= 3) sql += kShippedV3;
      ASSERT_EQ(
          raw.Exec("BEGIN;" + sql + absl::StrCat("PRAGMA user_version = ", version, ";COMMIT")),
          SQLITE_OK)
          << raw.last_error();
    }
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    RawDb raw(path);
    EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
    EXPECT_EQ(DescribeSchema(raw), fresh) << "migrated from version " << version;
    // The CHECK constraints came along too.
    EXPECT_EQ(raw.Exec("INSERT INTO runs(run_key, experiment, agent, seed, trials, config, status) "
                       "VALUES('k', 'hunting', 'mmrl', 1, 1, '{}', 'bogus')"),
              SQLITE_CONSTRAINT);
  }
}

TEST_F(ResultsStoreTest, StoresNamedScalarsAndTraces) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RunResult result = Result(0, 2, 2);
  for (TrialMetrics& t : result.trials) {
    t.scalars = {{"upright_time", 3.5 + t.trial}, {"sigma", 0.25}};
    t.module_scalars = {{{"a21", -9.0}}, {{"a21", 9.0}}};
  }
  result.trials[1].trace_columns = {"t", "theta"};
  result.trials[1].trace = {0.0, 0.1, 0.01, 0.2};
  ASSERT_TRUE(store->InsertCompletedRun(Plan("p", 2), result).ok());
  RawDb raw(path_);
  EXPECT_EQ(raw.Text("SELECT group_concat(upright_time) FROM trials"), "4.5,5.5");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trial_metrics WHERE name = 'sigma'"), 2);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trial_metrics WHERE name = 'upright_time'"), 0);
  EXPECT_EQ(raw.Text("SELECT group_concat(value) FROM module_metrics WHERE trial = 2"), "-9.0,9.0");
  EXPECT_EQ(raw.Text("SELECT columns || data FROM traces"),
            "[\"t\",\"theta\"][0,0.10000000000000001,0.01,0.20000000000000001]");
  // A ragged trace is refused.
  result.trials[1].trace.push_back(1.0);
  EXPECT_FALSE(store->InsertCompletedRun(Plan("q", 2), result).ok());
}

TEST_F(ResultsStoreTest, OpenEnablesWal) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Text("PRAGMA journal_mode"), "wal");
}

TEST_F(ResultsStoreTest, InsertCompletedRunRoundTripsBitExactly) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const double kPointThree = 0.1 + 0.2;  // 0.30000000000000004
  const double kInf = std::numeric_limits<double>::infinity();
  RunResult result;
  result.run_id = 12345;  // ignored: the store assigns the id
  result.trials = {
      {1,
       17,
       kPointThree,
       true,
       2,
       {kPointThree, 0.7},
       {1.0 / 3.0, 2.0 / 3.0},
       {},
       {},
       {},
       {},
       0,
       {},
       {},
       {}},
      {2, 0, -1.5e-300, false, 3, {0.5, 0.5}, {0.0, 0.0}, {}, {}, {}, {}, 0, {}, {}, {}},
      {3, 200, 1e22, false, 0, {0.25, 0.75}, {0.125}, {}, {}, {}, {}, 0, {}, {}, {}},  // likelihood
                                                                                       // of module
                                                                                       // 1 missing
  };
  const std::vector<double> values = {
      kPointThree,    1.0 / 3.0,    -0.0, 5e-324, std::numeric_limits<double>::max(),
      -123456789.125, std::nan(""), kInf, -kInf};
  result.snapshots = {{3, 0, "value", values}, {3, 1, "prediction", {}}};

  absl::StatusOr<int64_t> run_id = store->InsertCompletedRun(Plan("solo", 3, 42), result);
  ASSERT_TRUE(run_id.ok()) << run_id.status();
  const std::string id = std::to_string(*run_id);

  RawDb raw(path_);
  raw.ForEachRow(
      "SELECT sweep_id IS NULL, run_key, experiment, agent, seed, trials, config, "
      "status, error IS NULL, created_at, finished_at FROM runs WHERE run_id = " +
          id,
      [&](sqlite3_stmt* s) {
        EXPECT_EQ(sqlite3_column_int(s, 0), 1);
        EXPECT_EQ(RawDb::ColumnText(s, 1), "solo");
        EXPECT_EQ(RawDb::ColumnText(s, 2), "hunting");
        EXPECT_EQ(RawDb::ColumnText(s, 3), "mmrl");
        EXPECT_EQ(sqlite3_column_int64(s, 4), 42);
        EXPECT_EQ(sqlite3_column_int64(s, 5), 3);
        EXPECT_EQ(RawDb::ColumnText(s, 6), Plan("solo", 3, 42).config_json);
        EXPECT_EQ(RawDb::ColumnText(s, 7), "done");
        EXPECT_EQ(sqlite3_column_int(s, 8), 1);
        for (int col : {9, 10}) {  // ISO-8601 UTC, e.g. 2024-01-31T12:34:56.789Z
          const std::string t = RawDb::ColumnText(s, col);
          ASSERT_EQ(t.size(), 24u) << t;
          EXPECT_EQ(t[4], '-') << t;
          EXPECT_EQ(t[10], 'T') << t;
          EXPECT_EQ(t[19], '.') << t;
          EXPECT_EQ(t[23], 'Z') << t;
        }
      });

  int rows = 0;
  raw.ForEachRow("SELECT trial, steps, reward, terminated, condition FROM trials WHERE run_id = " +
                     id + " ORDER BY trial",
                 [&](sqlite3_stmt* s) {
                   const TrialMetrics& want = result.trials[rows++];
                   EXPECT_EQ(sqlite3_column_int(s, 0), want.trial);
                   EXPECT_EQ(sqlite3_column_int(s, 1), want.steps);
                   EXPECT_EQ(sqlite3_column_type(s, 2), SQLITE_FLOAT);
                   EXPECT_EQ(Bits(sqlite3_column_double(s, 2)), Bits(want.reward)) << want.trial;
                   EXPECT_EQ(sqlite3_column_int(s, 3), want.terminated ? 1 : 0);
                   EXPECT_EQ(sqlite3_column_int(s, 4), want.condition);
                 });
  EXPECT_EQ(rows, 3);

  rows = 0;
  raw.ForEachRow(
      "SELECT trial, module, responsibility, likelihood FROM module_trials WHERE run_id = " + id +
          " ORDER BY trial, module",
      [&](sqlite3_stmt* s) {
        const int trial = sqlite3_column_int(s, 0);
        const int module = sqlite3_column_int(s, 1);
        ASSERT_GE(trial, 1);
        ASSERT_LE(trial, 3);
        const TrialMetrics& want = result.trials[trial - 1];
        ASSERT_LT(module, 2);
        EXPECT_EQ(Bits(sqlite3_column_double(s, 2)), Bits(want.responsibility[module]));
        if (static_cast<size_t>(module) < want.likelihood.size()) {
          EXPECT_EQ(Bits(sqlite3_column_double(s, 3)), Bits(want.likelihood[module]));
        } else {
          EXPECT_EQ(sqlite3_column_type(s, 3), SQLITE_NULL) << "trial " << trial;
        }
        ++rows;
      });
  EXPECT_EQ(rows, 6);

  // The snapshot is a JSON array of "%.17g" numbers, null where not finite.
  std::string expected = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) expected += ",";
    char buffer[40];
    std::snprintf(buffer, sizeof(buffer), "%.17g", values[i]);
    expected += std::isfinite(values[i]) ? buffer : "null";
  }
  expected += "]";
  const std::string data = raw.Text("SELECT data FROM snapshots WHERE run_id = " + id +
                                    " AND trial = 3 AND module = 0 AND kind = 'value'");
  EXPECT_EQ(data, expected);
  // ... and parsing it gives back the very same bits.
  const char* p = data.c_str() + 1;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      EXPECT_EQ(std::string(p, 4), "null") << i;
      p += 4;
    } else {
      char* end = nullptr;
      const double parsed = std::strtod(p, &end);
      EXPECT_EQ(Bits(parsed), Bits(values[i])) << i << ": " << data;
      p = end;
    }
    EXPECT_EQ(*p, i + 1 < values.size() ? ',' : ']');
    ++p;
  }
  EXPECT_EQ(raw.Text("SELECT data FROM snapshots WHERE run_id = " + id +
                     " AND kind = "
                     "'prediction'"),
            "[]");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM snapshots"), 2);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM pragma_foreign_key_check"), 0);
}

TEST_F(ResultsStoreTest, InsertCompletedRunRejectsBadTrialsAndWritesNothing) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RunResult gap = Result(0, 3, 2);
  gap.trials[1].trial = 3;  // 1, 3, 3
  EXPECT_EQ(store->InsertCompletedRun(Plan("gap", 3), gap).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->InsertCompletedRun(Plan("short", 4), Result(0, 3, 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->InsertCompletedRun(Plan("none", 0), RunResult{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A duplicate snapshot is caught by the primary key, mid-transaction: the run
  // row and its trials already written must be rolled back.
  RunResult duplicate = Result(0, 2, 2);
  duplicate.snapshots.push_back(duplicate.snapshots[0]);
  absl::StatusOr<int64_t> id = store->InsertCompletedRun(Plan("dup", 2), duplicate);
  EXPECT_FALSE(id.ok());
  EXPECT_TRUE(absl::StrContains(id.status().message(), "snapshots")) << id.status().message();

  RawDb raw(path_);
  for (const std::string table : {"runs", "trials", "module_trials", "snapshots"}) {
    EXPECT_EQ(raw.Int("SELECT count(*) FROM " + table), 0) << table;
  }
  // The store is still usable after the failed transactions.
  EXPECT_TRUE(store->InsertCompletedRun(Plan("ok", 2), Result(0, 2, 2)).ok());
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials"), 2);
}

TEST_F(ResultsStoreTest, EnsureSweepCreatesPendingRuns) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const uint64_t kMaxSeed = (uint64_t{1} << 63) - 1;
  const std::vector<PlannedRun> runs = {Plan("agent=mmrl,seed=1", 5, kMaxSeed),
                                        Plan("agent=cql,seed=1", 6, 0)};
  absl::StatusOr<int64_t> sweep = store->EnsureSweep("fig3", R"({"name":"fig3"})", runs);
  ASSERT_TRUE(sweep.ok()) << sweep.status();

  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(*sweep);
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const RunRow& row = (*rows)[i];
    EXPECT_EQ(row.sweep_id, *sweep);
    EXPECT_EQ(row.status, "pending");
    EXPECT_EQ(row.error, "");
    EXPECT_EQ(row.plan.run_key, runs[i].run_key);
    EXPECT_EQ(row.plan.experiment, runs[i].experiment);
    EXPECT_EQ(row.plan.agent, runs[i].agent);
    EXPECT_EQ(row.plan.seed, runs[i].seed);
    EXPECT_EQ(row.plan.trials, runs[i].trials);
    EXPECT_EQ(row.plan.config_json, runs[i].config_json);
  }
  EXPECT_LT((*rows)[0].run_id, (*rows)[1].run_id);

  rows = store->ListRuns(*sweep, "pending");
  ASSERT_TRUE(rows.ok()) << rows.status();
  EXPECT_EQ(rows->size(), 2u);
  rows = store->ListRuns(*sweep, "done");
  ASSERT_TRUE(rows.ok()) << rows.status();
  EXPECT_TRUE(rows->empty());
  EXPECT_EQ(store->ListRuns(*sweep, "finished").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->ListRuns(*sweep + 100).status().code(), absl::StatusCode::kNotFound);

  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE created_at LIKE '____-__-__T__:__:__.___Z' "
                    "AND finished_at IS NULL"),
            2);
  EXPECT_EQ(raw.Text("SELECT spec FROM sweeps"), R"({"name":"fig3"})");
}

TEST_F(ResultsStoreTest, ResumeSameSweepWritesNothing) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const int64_t sweep = MakeSweep(*store);
  RawDb raw(path_);
  // data_version changes when another connection commits a change.
  const int64_t version = raw.Int("PRAGMA data_version");
  const int64_t runs = raw.Int("SELECT count(*) FROM runs");

  EXPECT_EQ(MakeSweep(*store), sweep);
  absl::StatusOr<int64_t> again = store->EnsureSweep("s", R"({"sweep":1})", {});
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(*again, sweep);

  EXPECT_EQ(raw.Int("PRAGMA data_version"), version);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs"), runs);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sweeps"), 1);
}

TEST_F(ResultsStoreTest, ChangedSpecUnderSameNameIsRefused) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t version = raw.Int("PRAGMA data_version");

  const std::vector<PlannedRun> runs = {Plan("d", 9)};
  absl::StatusOr<int64_t> changed = store->EnsureSweep("s", R"({"sweep":2})", runs);
  EXPECT_EQ(changed.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(changed.status().message(), "sweep 's'"))
      << changed.status().message();
  EXPECT_TRUE(absl::StrContains(changed.status().message(), "different specification"))
      << changed.status().message();

  EXPECT_EQ(raw.Int("PRAGMA data_version"), version);
  EXPECT_EQ(raw.Text("SELECT spec FROM sweeps WHERE name = 's'"), R"({"sweep":1})");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs"), 3);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE run_key = 'd'"), 0);
}

TEST_F(ResultsStoreTest, EnsureSweepRejectsInvalidPlansAndWritesNothing) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const auto code = [&](const std::string& name, std::vector<PlannedRun> runs) {
    return store->EnsureSweep(name, "{}", runs).status().code();
  };
  EXPECT_EQ(code("", {Plan("a", 1)}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code("dup", {Plan("a", 1), Plan("b", 1), Plan("a", 2)}),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code("seed", {Plan("a", 1), Plan("b", 1, uint64_t{1} << 63)}),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code("trials", {Plan("a", 1), Plan("b", 0)}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code("emptykey", {Plan("", 1)}), absl::StatusCode::kInvalidArgument);

  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sweeps"), 0);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs"), 0);
}

TEST_F(ResultsStoreTest, CommitRunsMarksRunsDone) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const int64_t sweep = MakeSweep(*store, /*trials_a=*/5);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a");
  const int64_t b = RunId(raw, "b");
  const std::vector<RunResult> results = {Result(a, 5, 4), Result(b, 2, 4)};
  ASSERT_TRUE(store->CommitRuns(results).ok());

  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials WHERE run_id = " + std::to_string(a)), 5);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM module_trials WHERE run_id = " + std::to_string(a)), 20);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM snapshots WHERE run_id = " + std::to_string(b)), 4);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'done' AND error IS NULL AND "
                    "finished_at IS NOT NULL"),
            2);
  absl::StatusOr<std::vector<RunRow>> pending = store->ListRuns(sweep, "pending");
  ASSERT_TRUE(pending.ok()) << pending.status();
  ASSERT_EQ(pending->size(), 1u);
  EXPECT_EQ((*pending)[0].plan.run_key, "c");
  EXPECT_TRUE(store->CommitRuns({}).ok());
}

// The bulk paths: trials go in 64 rows per INSERT and module rows 64 at a
// time across trials, the remainders one by one. 130 trials of 0..4 modules
// (some without a likelihood, some with an upright_time) cover full groups,
// groups that span trials and both remainders; every row must read back.
TEST_F(ResultsStoreTest, CommitRunsStoresEveryRowOfLargeRuns) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  constexpr int kTrials = 130;
  MakeSweep(*store, kTrials);
  RawDb raw(path_);
  RunResult result;
  result.run_id = RunId(raw, "a");
  int module_rows = 0;
  for (int t = 1; t <= kTrials; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = t * 3;
    m.reward = 0.1 * t;
    m.terminated = t % 3 == 0;
    m.condition = t % 4;
    const int modules = t % 5;
    for (int i = 0; i < modules; ++i) {
      m.responsibility.push_back(1.0 / (t + i));
      if (t % 7 != 0) m.likelihood.push_back(1.0 / (2 * t + i));
    }
    if (t % 2 == 0) m.scalars.push_back({"upright_time", 0.5 * t});
    module_rows += modules;
    result.trials.push_back(m);
  }
  ASSERT_TRUE(store->CommitRuns(std::span(&result, 1)).ok());

  const std::string id = std::to_string(result.run_id);
  int rows = 0;
  raw.ForEachRow(
      "SELECT trial, steps, reward, terminated, condition, upright_time FROM trials WHERE run_id "
      "= " +
          id + " ORDER BY trial",
      [&](sqlite3_stmt* s) {
        const TrialMetrics& want = result.trials[rows++];
        EXPECT_EQ(sqlite3_column_int(s, 0), want.trial);
        EXPECT_EQ(sqlite3_column_int(s, 1), want.steps);
        EXPECT_EQ(Bits(sqlite3_column_double(s, 2)), Bits(want.reward));
        EXPECT_EQ(sqlite3_column_int(s, 3), want.terminated ? 1 : 0);
        EXPECT_EQ(sqlite3_column_int(s, 4), want.condition);
        if (want.scalars.empty()) {
          EXPECT_EQ(sqlite3_column_type(s, 5), SQLITE_NULL) << want.trial;
        } else {
          EXPECT_EQ(Bits(sqlite3_column_double(s, 5)), Bits(want.scalars[0].value));
        }
      });
  EXPECT_EQ(rows, kTrials);
  rows = 0;
  raw.ForEachRow(
      "SELECT trial, module, responsibility, likelihood FROM module_trials WHERE run_id = " + id +
          " ORDER BY trial, module",
      [&](sqlite3_stmt* s) {
        const TrialMetrics& want = result.trials[sqlite3_column_int(s, 0) - 1];
        const size_t m = static_cast<size_t>(sqlite3_column_int(s, 1));
        ASSERT_LT(m, want.responsibility.size());
        EXPECT_EQ(Bits(sqlite3_column_double(s, 2)), Bits(want.responsibility[m]));
        if (m < want.likelihood.size()) {
          EXPECT_EQ(Bits(sqlite3_column_double(s, 3)), Bits(want.likelihood[m]));
        } else {
          EXPECT_EQ(sqlite3_column_type(s, 3), SQLITE_NULL);
        }
        ++rows;
      });
  EXPECT_EQ(rows, module_rows);
  EXPECT_NE(module_rows % 64, 0);                               // a remainder exists
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trial_metrics"), 0);  // upright_time is a column
  // The store keeps the references SQLite does not enforce on its connection.
  EXPECT_EQ(raw.Int("SELECT count(*) FROM pragma_foreign_key_check"), 0);
}

// Runs whose every trial has the same module count go in per trial (the
// module index a literal, the trial number bound once): 1, 3, 4 and 300
// modules (300: more than the grouped statements take, rows in groups of 64)
// in one commit, the 4-module statements used by two runs with another run
// between them, trial counts that leave remainders; every row must read back
// under its own run, with NULL where a likelihood is missing.
TEST_F(ResultsStoreTest, CommitRunsStoresRunsOfUniformModuleCounts) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const std::vector<std::pair<int, int>> shapes = {{4, 203}, {3, 90}, {4, 65}, {1, 300}, {300, 3}};
  std::vector<PlannedRun> plans;
  for (size_t r = 0; r < shapes.size(); ++r)
    plans.push_back(Plan("u" + std::to_string(r), shapes[r].second));
  absl::StatusOr<int64_t> sweep = store->EnsureSweep("uniform", "{}", plans);
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(*sweep);
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), shapes.size());
  std::vector<RunResult> results;
  for (size_t r = 0; r < shapes.size(); ++r) {
    RunResult result = Result((*rows)[r].run_id, shapes[r].second, shapes[r].first);
    for (TrialMetrics& t : result.trials) {
      if (t.trial % 5 == 0) t.likelihood.clear();                          // none reported
      if (t.trial % 7 == 0) t.likelihood.resize(t.likelihood.size() / 2);  // some
    }
    results.push_back(std::move(result));
  }
  ASSERT_TRUE(store->CommitRuns(results).ok());

  RawDb raw(path_);
  for (const RunResult& want : results) {
    size_t expected = 0;
    for (const TrialMetrics& t : want.trials) expected += t.responsibility.size();
    size_t seen = 0;
    raw.ForEachRow(
        "SELECT trial, module, responsibility, likelihood FROM module_trials WHERE run_id = " +
            std::to_string(want.run_id) + " ORDER BY trial, module",
        [&](sqlite3_stmt* s) {
          const TrialMetrics& t = want.trials[static_cast<size_t>(sqlite3_column_int(s, 0)) - 1];
          const size_t m = static_cast<size_t>(sqlite3_column_int(s, 1));
          ASSERT_LT(m, t.responsibility.size());
          EXPECT_EQ(sqlite3_column_type(s, 1), SQLITE_INTEGER);
          EXPECT_EQ(Bits(sqlite3_column_double(s, 2)), Bits(t.responsibility[m]));
          if (m < t.likelihood.size()) {
            EXPECT_EQ(Bits(sqlite3_column_double(s, 3)), Bits(t.likelihood[m]));
          } else {
            EXPECT_EQ(sqlite3_column_type(s, 3), SQLITE_NULL) << t.trial << " " << m;
          }
          ++seen;
        });
    EXPECT_EQ(seen, expected) << "run " << want.run_id;
  }
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
}

// Named scalars go in 64 rows per INSERT too: 150 trials with 0-2 trial
// scalars and 0-3 modules of 0-2 scalars each (full groups, groups across
// trials, both remainders); every value reads back under its trial, module
// and name, a NaN as NULL.
TEST_F(ResultsStoreTest, CommitRunsStoresManyNamedScalars) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  constexpr int kTrials = 150;
  MakeSweep(*store, kTrials);
  RawDb raw(path_);
  RunResult result;
  result.run_id = RunId(raw, "a");
  std::map<std::string, double> want_trial, want_module;      // "trial/name", "trial/module/name"
  static constexpr const char* kTrialNames[] = {"s0", "s1"};  // NamedValue: static storage
  static constexpr const char* kModuleNames[] = {"a20", "a21"};
  for (int t = 1; t <= kTrials; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = t;
    m.condition = 0;
    for (int k = 0; k < t % 3; ++k) {
      const std::string name = kTrialNames[k];
      const double value = k == 1 && t % 10 == 0 ? std::nan("") : 0.25 * t + k;
      m.scalars.push_back({kTrialNames[k], value});
      want_trial[std::to_string(t) + "/" + name] = value;
    }
    m.module_scalars.resize(static_cast<size_t>(t % 4));
    for (size_t i = 0; i < m.module_scalars.size(); ++i) {
      for (int k = 0; k < (t + static_cast<int>(i)) % 3; ++k) {
        const std::string name = kModuleNames[k];
        const double value = 1.0 / static_cast<double>(t + static_cast<int>(i) + k);
        m.module_scalars[i].push_back({kModuleNames[k], value});
        want_module[std::to_string(t) + "/" + std::to_string(i) + "/" + name] = value;
      }
    }
    result.trials.push_back(m);
  }
  ASSERT_GT(want_trial.size(), 64u);
  ASSERT_NE(want_trial.size() % 64, 0u);
  ASSERT_GT(want_module.size(), 64u);
  ASSERT_NE(want_module.size() % 64, 0u);
  ASSERT_TRUE(store->CommitRuns(std::span(&result, 1)).ok());

  const std::string id = std::to_string(result.run_id);
  std::map<std::string, double> got_trial, got_module;
  raw.ForEachRow(
      "SELECT trial, name, value FROM trial_metrics WHERE run_id = " + id, [&](sqlite3_stmt* s) {
        const std::string key = std::to_string(sqlite3_column_int(s, 0)) + "/" +
                                reinterpret_cast<const char*>(sqlite3_column_text(s, 1));
        got_trial[key] =
            sqlite3_column_type(s, 2) == SQLITE_NULL ? std::nan("") : sqlite3_column_double(s, 2);
      });
  raw.ForEachRow("SELECT trial, module, name, value FROM module_metrics WHERE run_id = " + id,
                 [&](sqlite3_stmt* s) {
                   const std::string key = std::to_string(sqlite3_column_int(s, 0)) + "/" +
                                           std::to_string(sqlite3_column_int(s, 1)) + "/" +
                                           reinterpret_cast<const char*>(sqlite3_column_text(s, 2));
                   got_module[key] = sqlite3_column_double(s, 3);
                 });
  ASSERT_EQ(got_trial.size(), want_trial.size());
  for (const auto& [key, value] : want_trial) {
    ASSERT_TRUE(got_trial.count(key)) << key;
    if (std::isnan(value)) {
      EXPECT_TRUE(std::isnan(got_trial[key])) << key;
    } else {
      EXPECT_EQ(Bits(got_trial[key]), Bits(value)) << key;
    }
  }
  EXPECT_EQ(got_module.size(), want_module.size());
  for (const auto& [key, value] : want_module) {
    ASSERT_TRUE(got_module.count(key)) << key;
    EXPECT_EQ(Bits(got_module[key]), Bits(value)) << key;
  }
}

// Delegated checkpoints: the WAL hook asks the checkpointer, which copies the
// WAL back on its own connection; every row is still there afterwards.
TEST_F(ResultsStoreTest, DelegatedCheckpointsRunOnTheCheckpointer) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<std::unique_ptr<WalCheckpointer>> checkpointer = WalCheckpointer::Start(path_);
  ASSERT_TRUE(checkpointer.ok()) << checkpointer.status();
  store->DelegateCheckpoints(checkpointer->get());
  constexpr int kTrials = 20000;  // ~2 000 WAL pages with 4 module rows each
  const std::vector<PlannedRun> plans = {Plan("a", kTrials), Plan("b", kTrials)};
  absl::StatusOr<int64_t> sweep = store->EnsureSweep("big", "{}", plans);
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(*sweep);
  ASSERT_TRUE(rows.ok()) << rows.status();
  for (const RunRow& row : *rows) {
    const RunResult result = Result(row.run_id, kTrials, 4);
    ASSERT_TRUE(store->CommitRuns(std::span(&result, 1)).ok());
  }
  for (int i = 0; i < 1000 && (*checkpointer)->checkpoints() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GT((*checkpointer)->checkpoints(), 0);
  // The checkpoints copied the WAL into the database file while the writer
  // was still open (a checkpointer that never read the database did nothing:
  // the file stayed at its schema's few pages until the writer closed).
  EXPECT_GT(std::filesystem::file_size(path_), 1u << 20);
  EXPECT_GT((*checkpointer)->cpu_seconds(), 0);
  store.reset();  // before the checkpointer it delegates to
  checkpointer->reset();
  RawDb raw(path_);
  EXPECT_EQ(raw.Text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials"), 2 * kTrials);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM module_trials"), 8 * kTrials);
}

TEST_F(ResultsStoreTest, CommitRunsIsAtomic) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a");
  const int64_t b = RunId(raw, "b");
  const int64_t version = raw.Int("PRAGMA data_version");

  // The second result has 3 trials where 2 were requested: found only inside
  // the transaction, after the first run's rows went in.
  std::vector<RunResult> batch = {Result(a, 2, 4), Result(b, 3, 4)};
  EXPECT_EQ(store->CommitRuns(batch).code(), absl::StatusCode::kInvalidArgument);
  // The second result names a run that does not exist.
  batch = {Result(a, 2, 4), Result(9999, 2, 4)};
  EXPECT_EQ(store->CommitRuns(batch).code(), absl::StatusCode::kNotFound);
  // The second result is misnumbered (found before the transaction).
  batch = {Result(a, 2, 4), Result(b, 2, 4)};
  batch[1].trials[1].trial = 1;
  EXPECT_EQ(store->CommitRuns(batch).code(), absl::StatusCode::kInvalidArgument);
  // The same run twice.
  batch = {Result(a, 2, 4), Result(a, 2, 4)};
  EXPECT_EQ(store->CommitRuns(batch).code(), absl::StatusCode::kInvalidArgument);

  EXPECT_EQ(raw.Int("PRAGMA data_version"), version);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'pending'"), 3);
  for (const std::string table : {"trials", "module_trials", "snapshots", "trial_metrics",
                                  "module_metrics", "traces", "provenance"}) {
    EXPECT_EQ(raw.Int("SELECT count(*) FROM " + table), 0) << table;
  }
}

TEST_F(ResultsStoreTest, CommitRunsRefusesDoneRun) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a");
  const int64_t b = RunId(raw, "b");
  const std::vector<RunResult> first = {Result(a, 2, 4)};
  ASSERT_TRUE(store->CommitRuns(first).ok());

  const std::vector<RunResult> again = {Result(b, 2, 4), Result(a, 2, 4)};
  const absl::Status status = store->CommitRuns(again);
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(status.message(), "already done")) << status.message();
  EXPECT_EQ(raw.Text("SELECT status FROM runs WHERE run_id = " + std::to_string(b)), "pending");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials"), 2);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials WHERE run_id = " + std::to_string(b)), 0);
}

TEST_F(ResultsStoreTest, FailRunRecordsErrorAndAllowsRetry) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a");
  const std::string where = " FROM runs WHERE run_id = " + std::to_string(a);
  ASSERT_TRUE(store->FailRun(a, "worker 3 lost its lease").ok());
  EXPECT_EQ(raw.Text("SELECT status" + where), "failed");
  EXPECT_EQ(raw.Text("SELECT error" + where), "worker 3 lost its lease");
  EXPECT_EQ(raw.Int("SELECT finished_at IS NOT NULL" + where), 1);
  EXPECT_EQ(store->FailRun(9999, "x").code(), absl::StatusCode::kNotFound);

  // A retry may commit a failed run; that clears the error.
  const std::vector<RunResult> results = {Result(a, 2, 1)};
  ASSERT_TRUE(store->CommitRuns(results).ok());
  EXPECT_EQ(raw.Text("SELECT status" + where), "done");
  EXPECT_EQ(raw.Int("SELECT error IS NULL" + where), 1);
  // A done run is not relabelled by a late failure report.
  EXPECT_EQ(store->FailRun(a, "late").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(raw.Text("SELECT status" + where), "done");
}

TEST_F(ResultsStoreTest, RefusesFileThatIsNotADatabase) {
  for (const size_t size : {size_t{10}, size_t{8192}}) {
    std::string garbage(size, '\0');
    for (size_t i = 0; i < size; ++i) garbage[i] = static_cast<char>((i * 131 + 7) % 251);
    {
      std::ofstream out(path_, std::ios::binary | std::ios::trunc);
      out << garbage;
    }
    absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
    ASSERT_FALSE(store.ok()) << size;
    EXPECT_TRUE(store.status().code() == absl::StatusCode::kFailedPrecondition ||
                store.status().code() == absl::StatusCode::kInvalidArgument)
        << store.status();
    EXPECT_TRUE(absl::StrContains(store.status().message(), path_)) << store.status().message();
    EXPECT_TRUE(absl::StrContains(store.status().message(), "not an SQLite database"))
        << store.status().message();
    // The file is left exactly as it was, and no WAL was created beside it.
    EXPECT_EQ(ReadFile(path_).value(), garbage) << size;
    EXPECT_FALSE(std::filesystem::exists(path_ + "-wal"));
  }
}

TEST_F(ResultsStoreTest, RefusesNewerSchemaVersion) {
  {
    RawDb raw(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    ASSERT_EQ(raw.Exec("CREATE TABLE future(x); PRAGMA user_version = 99"), SQLITE_OK);
  }
  absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(store.status().message(), path_)) << store.status().message();
  EXPECT_TRUE(absl::StrContains(
      store.status().message(),
      absl::StrCat("schema version 99, newer than this mmrl-farm (", kSchemaVersion, ")")))
      << store.status().message();
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), 99);
  EXPECT_EQ(raw.Text("PRAGMA journal_mode"), "delete");  // not even the journal mode changed
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sqlite_schema WHERE name = 'runs'"), 0);
}

TEST_F(ResultsStoreTest, RefusesForeignDatabaseWithoutVersion) {
  {
    RawDb raw(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    ASSERT_EQ(raw.Exec("CREATE TABLE someone_elses(x)"), SQLITE_OK);
  }
  absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(store.status().message(), path_)) << store.status().message();
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM sqlite_schema WHERE name = 'runs'"), 0);
}

TEST_F(ResultsStoreTest, OpenInMissingDirectoryNamesPath) {
  path_ = (dir_ / "no" / "such" / "dir" / "results.db").string();
  absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(path_);
  ASSERT_FALSE(store.ok());
  EXPECT_TRUE(absl::StrContains(store.status().message(), path_)) << store.status().message();
}

TEST_F(ResultsStoreTest, TwoStoresShareOneDatabase) {
  std::unique_ptr<ResultsStore> coordinator = OpenStore();
  ASSERT_NE(coordinator, nullptr);
  const int64_t sweep = MakeSweep(*coordinator);
  std::unique_ptr<ResultsStore> standalone = OpenStore();  // e.g. a concurrent `mmrl run`
  ASSERT_NE(standalone, nullptr);
  ASSERT_TRUE(standalone->InsertCompletedRun(Plan("solo", 2), Result(0, 2, 1)).ok());
  absl::StatusOr<std::vector<RunRow>> rows = coordinator->ListRuns(sweep);
  ASSERT_TRUE(rows.ok()) << rows.status();
  const std::vector<RunResult> results = {Result((*rows)[0].run_id, 2, 1)};
  ASSERT_TRUE(coordinator->CommitRuns(results).ok());
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'done'"), 2);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
}

TEST_F(ResultsStoreTest, InMemoryDatabaseWorks) {
  absl::StatusOr<std::unique_ptr<ResultsStore>> store = ResultsStore::Open(":memory:");
  ASSERT_TRUE(store.ok()) << store.status();
  absl::StatusOr<int64_t> id = (*store)->InsertCompletedRun(Plan("solo", 2), Result(0, 2, 3));
  EXPECT_TRUE(id.ok()) << id.status();
}

TEST_F(ResultsStoreTest, ReaderReadsWhileWriteTransactionIsOpen) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const int64_t sweep = MakeSweep(*store);
  RawDb writer(path_);
  RawDb reader(path_);
  sqlite3_busy_timeout(reader.get(), 0);  // a blocked read fails at once
  ASSERT_EQ(writer.Exec("BEGIN IMMEDIATE"), SQLITE_OK);
  ASSERT_EQ(writer.Exec("INSERT INTO sweeps(name, spec) VALUES('t', '{}')"), SQLITE_OK);

  EXPECT_EQ(reader.Int("SELECT count(*) FROM sweeps"), 1);  // committed data only
  EXPECT_EQ(reader.Int("SELECT count(*) FROM runs"), 3);
  // The store's own reads are not blocked either.
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(sweep);
  ASSERT_TRUE(rows.ok()) << rows.status();
  EXPECT_EQ(rows->size(), 3u);

  ASSERT_EQ(writer.Exec("COMMIT"), SQLITE_OK);
  EXPECT_EQ(reader.Int("SELECT count(*) FROM sweeps"), 2);
}

TEST_F(ResultsStoreTest, WriterIsNotBlockedByOpenReader) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb reader(path_);
  const int64_t a = RunId(reader, "a");
  const std::string status_of_a = "SELECT status FROM runs WHERE run_id = " + std::to_string(a);
  // An open read transaction holding a snapshot: in rollback-journal mode it
  // would keep the writer from committing until the 5 s busy timeout.
  ASSERT_EQ(reader.Exec("BEGIN"), SQLITE_OK);
  EXPECT_EQ(reader.Text(status_of_a), "pending");

  const auto start = std::chrono::steady_clock::now();
  const std::vector<RunResult> results = {Result(a, 2, 4)};
  const absl::Status status = store->CommitRuns(results);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_LT(elapsed, std::chrono::seconds(1));

  EXPECT_EQ(reader.Text(status_of_a), "pending");  // its snapshot is unchanged
  ASSERT_EQ(reader.Exec("COMMIT"), SQLITE_OK);
  EXPECT_EQ(reader.Text(status_of_a), "done");
}

}  // namespace
}  // namespace mmrl::store

// ---- Schema v2 and the farm's writes ----------------------------------------

namespace mmrl::store {
namespace {

TEST_F(ResultsStoreTest, MigratesVersion1DatabaseKeepingItsRows) {
  {
    // A version-1 file with a sweep of three runs.
    RawDb raw(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    ASSERT_EQ(raw.Exec(std::string(kShippedV1) +
                       "INSERT INTO sweeps(name, spec) VALUES('s', '{}'); "
                       "INSERT INTO runs(sweep_id, run_key, experiment, agent, seed, trials, "
                       "config, status) VALUES(1, 'a', 'hunting', 'mmrl', 7, 2, '{\"a\":1}', "
                       "'pending'), (1, 'b', 'hunting', 'mmrl', 7, 2, '{\"b\":1}', 'pending'), "
                       "(1, 'c', 'hunting', 'mmrl', 7, 2, '{\"c\":1}', 'done'); "
                       "PRAGMA user_version = 1"),
              SQLITE_OK)
        << raw.last_error();
  }
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE lease_epoch = 0 AND attempts = 0"), 3);
  EXPECT_EQ(raw.Text("SELECT group_concat(run_key || status) FROM runs"),
            "apending,bpending,cdone");
}

// A version-3 store (before provenance) with a done run: the migration adds
// the provenance table and keeps every row; the old run has no provenance
// row (unknown) and a run committed afterwards gets one.
TEST_F(ResultsStoreTest, MigratesVersion3DatabaseToProvenance) {
  {
    RawDb raw(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
    ASSERT_EQ(raw.Exec(absl::StrCat(
                  "BEGIN;", kShippedV1, kShippedV2, kShippedV3,
                  "INSERT INTO sweeps(name, spec) VALUES('s', '{}'); "
                  "INSERT INTO runs(sweep_id, run_key, experiment, agent, seed, trials, config, "
                  "status) VALUES(1, 'a', 'hunting', 'mmrl', 7, 1, '{\"a\":1}', 'done'), "
                  "(1, 'b', 'hunting', 'mmrl', 7, 2, '{\"b\":1}', 'pending'); "
                  "INSERT INTO trials VALUES(1, 1, 5, 1.0, 0, 0, NULL); "
                  "PRAGMA user_version = 3; COMMIT")),
              SQLITE_OK)
        << raw.last_error();
  }
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM provenance"), 0);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials"), 1);
  RunResult b = Result(2, 2, 0);
  b.provenance.process = std::make_shared<ProcessProvenance>();
  ASSERT_TRUE(store->CommitRuns(std::span(&b, 1)).ok());
  EXPECT_EQ(raw.Text("SELECT group_concat(run_id) FROM provenance"), "2");
}

// Version 7 (one run per configuration and seed): a version-6 store whose
// sweeps repeated runs migrates to one run per identity, linked from each of
// its sweeps. A twin with the same trials is merged (its rows deleted), a
// pending twin too, and a done twin whose trials differ (another build) is
// kept apart without an identity; a sweep's listing then names the kept run.
TEST_F(ResultsStoreTest, MigratesVersion6TwinsIntoOneRunPerConfiguration) {
  {
    std::unique_ptr<ResultsStore> store = OpenStore();
    ASSERT_NE(store, nullptr);
    const std::vector<PlannedRun> runs = {Plan("x", 2), Plan("y", 2)};
    ASSERT_TRUE(store->EnsureSweep("s1", "{}", runs).ok());
    ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(1, 2, 2), Result(2, 2, 2)}).ok());
  }
  {
    // As a version-6 build left it, with sweeps s2 and s3 repeating s1's runs.
    RawDb raw(path_, SQLITE_OPEN_READWRITE);
    const std::string x = Plan("x", 2).config_json, y = Plan("y", 2).config_json;
    ASSERT_EQ(
        raw.Exec(absl::StrCat(
            "BEGIN; DROP TABLE sweep_runs; DROP TABLE module_windows; DROP TABLE trial_epochs; "
            "DROP INDEX runs_by_identity; "
            "ALTER TABLE runs DROP COLUMN identity; "
            "INSERT INTO sweeps(name, spec) VALUES('s2', '{}'), ('s3', '{}'); "
            "INSERT INTO runs(run_id, sweep_id, run_key, experiment, agent, seed, trials, config, "
            "status) VALUES(3, 2, 'x2', 'hunting', 'mmrl', 7, 2, '",
            x,
            "', 'done'), "
            "(4, 2, 'y2', 'hunting', 'mmrl', 7, 2, '",
            y,
            "', 'done'), "
            "(5, 3, 'x3', 'hunting', 'mmrl', 7, 2, '",
            x,
            "', 'pending'); "
            "INSERT INTO trials SELECT 3, trial, steps, reward, terminated, condition, "
            "upright_time FROM trials WHERE run_id = 1; "
            "INSERT INTO module_trials SELECT 3, trial, module, responsibility, likelihood FROM "
            "module_trials WHERE run_id = 1; "
            "INSERT INTO trials SELECT 4, trial, steps + 1, reward, terminated, condition, "
            "upright_time FROM trials WHERE run_id = 2; "
            "INSERT INTO module_trials SELECT 4, trial, module, responsibility, likelihood FROM "
            "module_trials WHERE run_id = 2; "
            "PRAGMA user_version = 6; COMMIT")),
        SQLITE_OK)
        << raw.last_error();
  }
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(raw.Text("SELECT group_concat(run_id || ':' || coalesce(identity, 'NULL'), ' ') FROM "
                     "(SELECT run_id, identity FROM runs ORDER BY run_id)"),
            absl::StrCat("1:", RunIdentity(Plan("x", 2).config_json),
                         " 2:", RunIdentity(Plan("y", 2).config_json), " 4:NULL"));
  EXPECT_EQ(raw.Text("SELECT group_concat(sweep_id || run_key || '>' || run_id, ' ') FROM "
                     "(SELECT * FROM sweep_runs ORDER BY sweep_id, run_key)"),
            "1x>1 1y>2 2x2>1 2y2>4 3x3>1");
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials WHERE run_id = 3"), 0);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM module_trials WHERE run_id = 3"), 0);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials WHERE run_id = 4"), 2);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM pragma_foreign_key_check"), 0);
  // s3's pending twin is s1's done run now: nothing left to run.
  absl::StatusOr<std::vector<RunRow>> s3 = store->ListRuns(3);
  ASSERT_TRUE(s3.ok()) << s3.status();
  ASSERT_EQ(s3->size(), 1u);
  EXPECT_EQ((*s3)[0].run_id, 1);
  EXPECT_EQ((*s3)[0].plan.run_key, "x3");
  EXPECT_EQ((*s3)[0].status, "done");
}

// A sweep that plans a run another sweep (or `mmrl run`) stored is linked to
// it, whatever its status: one runs row, listed by both sweeps under their own
// keys; `mmrl run`'s insert of a stored configuration is ALREADY_EXISTS.
TEST_F(ResultsStoreTest, ASweepRefersToARunAnotherSweepPlanned) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  PlannedRun x = Plan("x", 2), y = Plan("y", 2);
  ASSERT_TRUE(store->EnsureSweep("s1", "{}", std::vector<PlannedRun>{x, y}).ok());
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(1, 2, 1)}).ok());
  PlannedRun x2 = x, z = Plan("z", 2);
  x2.run_key = "x-again";
  absl::StatusOr<int64_t> s2 = store->EnsureSweep("s2", "{}", std::vector<PlannedRun>{x2, z});
  ASSERT_TRUE(s2.ok()) << s2.status();
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs"), 3);
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(*s2);
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].run_id, 1);
  EXPECT_EQ((*rows)[0].plan.run_key, "x-again");
  EXPECT_EQ((*rows)[0].status, "done");
  EXPECT_EQ((*rows)[1].plan.run_key, "z");
  EXPECT_EQ((*rows)[1].status, "pending");
  absl::StatusOr<std::optional<std::pair<int64_t, std::string>>> found =
      store->FindRun(y.config_json);
  ASSERT_TRUE(found.ok());
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ(**found, std::make_pair(int64_t{2}, std::string("pending")));
  EXPECT_EQ(store->InsertCompletedRun(y, Result(0, 2, 1)).status().code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs"), 3);
  // Cancelling s2 cancels its runs, the one it shares included, never a done one.
  absl::StatusOr<int64_t> cancelled = store->CancelRuns(*s2);
  ASSERT_TRUE(cancelled.ok());
  EXPECT_EQ(*cancelled, 1);
  EXPECT_EQ(raw.Text("SELECT group_concat(status) FROM (SELECT status FROM runs ORDER BY run_id)"),
            "done,pending,cancelled");
}

// One provenance row per committed run, with the executor's facts and the
// attempt (1 + the run's expired leases); a result without a process writes
// none, a refused commit leaves none.
TEST_F(ResultsStoreTest, CommitsOneProvenanceRowPerRun) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a"), b = RunId(raw, "b"), c = RunId(raw, "c");
  auto process = std::make_shared<ProcessProvenance>();
  process->version = "0.1.0";
  process->git_commit = std::string(40, 'f');
  process->git_dirty = true;
  process->diff_hash = "00112233445566ff";
  process->compiler = "GNU 12.2.0";
  process->flags = "Release: -O3";
  process->eigen = "3.4.0";
  process->tbb = "2021.8.0";
  process->protobuf = "3.21.12";
  process->grpc = "1.51.1";
  process->sqlite = "3.40.1";
  process->fingerprint = "0123456789abcdef";
  process->host = "node7";
  process->pid = 4242;
  ASSERT_TRUE(store->RequeueRun(a, 2).ok());  // two leases of a expired
  RunResult ra = Result(a, 2, 1);
  ra.provenance.process = process;
  ra.provenance.threads = 3;
  ra.provenance.started_unix_ms = 1797555723456;  // 2026-12-18T01:02:03.456Z
  ra.provenance.finished_unix_ms = 1797555724000;
  ra.provenance.duration_s = 0.5;
  RunResult rb = Result(b, 2, 1);  // no process: unknown
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{ra, rb}).ok());
  EXPECT_EQ(raw.Int("SELECT count(*) FROM provenance"), 1);
  EXPECT_EQ(
      raw.Text("SELECT version || ' ' || git_commit || ' ' || git_dirty || ' ' || diff_hash "
               "|| ' ' || compiler || ' ' || flags || ' ' || eigen || ' ' || tbb || ' ' || "
               "protobuf || ' ' || grpc || ' ' || sqlite || ' ' || fingerprint || ' ' || host "
               "|| ' ' || pid || ' ' || threads || ' ' || attempt FROM provenance WHERE "
               "run_id = " +
               std::to_string(a)),
      absl::StrCat("0.1.0 ", std::string(40, 'f'),
                   " 1 00112233445566ff GNU 12.2.0 Release: -O3 3.4.0 2021.8.0 3.21.12 "
                   "1.51.1 3.40.1 0123456789abcdef node7 4242 3 3"));
  EXPECT_EQ(raw.Text("SELECT started_at || ' ' || finished_at || ' ' || duration_s FROM "
                     "provenance"),
            "2026-12-18T01:02:03.456Z 2026-12-18T01:02:04.000Z 0.5");

  // A refused commit (c requested 2 trials) writes no provenance either.
  RunResult rc = Result(c, 1, 1);
  rc.provenance.process = process;
  EXPECT_FALSE(store->CommitRuns(std::span(&rc, 1)).ok());
  EXPECT_EQ(raw.Int("SELECT count(*) FROM provenance WHERE run_id = " + std::to_string(c)), 0);

  // A standalone run is its first attempt.
  RunResult solo = Result(0, 1, 0);
  solo.provenance.process = process;
  absl::StatusOr<int64_t> id = store->InsertCompletedRun(Plan("solo", 1), solo);
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(raw.Int("SELECT attempt FROM provenance WHERE run_id = " + std::to_string(*id)), 1);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM pragma_foreign_key_check"), 0);
}

TEST_F(ResultsStoreTest, LeaseRequeueAndCancelUpdateRuns) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const int64_t sweep = MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a"), b = RunId(raw, "b");
  const std::vector<LeaseRecord> leases = {{a, 7}, {b, 3}};
  ASSERT_TRUE(store->RecordLeases(leases).ok());
  EXPECT_EQ(raw.Int("SELECT lease_epoch FROM runs WHERE run_key = 'a' AND status = 'running'"), 7);
  ASSERT_TRUE(store->RequeueRun(a, 1).ok());
  EXPECT_EQ(raw.Text("SELECT status || attempts FROM runs WHERE run_key = 'a'"), "pending1");
  absl::StatusOr<int64_t> requeued = store->RequeueInterrupted();
  ASSERT_TRUE(requeued.ok());
  EXPECT_EQ(*requeued, 1);  // b
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'pending'"), 3);
  const std::vector<RunResult> done = {Result(a, 2, 1)};
  ASSERT_TRUE(store->CommitRuns(done).ok());
  // A done run cannot be leased; nothing of the batch is written.
  const std::vector<LeaseRecord> bad = {{b, 9}, {a, 9}};
  EXPECT_TRUE(absl::IsFailedPrecondition(store->RecordLeases(bad)));
  EXPECT_EQ(raw.Int("SELECT lease_epoch FROM runs WHERE run_key = 'b'"), 3);
  absl::StatusOr<int64_t> cancelled = store->CancelRuns(sweep);
  ASSERT_TRUE(cancelled.ok());
  EXPECT_EQ(*cancelled, 2);
  EXPECT_EQ(raw.Text("SELECT status FROM runs WHERE run_key = 'a'"), "done");
  absl::StatusOr<std::vector<SweepRow>> sweeps = store->ListSweeps();
  ASSERT_TRUE(sweeps.ok());
  ASSERT_EQ(sweeps->size(), 1u);
  EXPECT_EQ((*sweeps)[0].name, "s");
  absl::StatusOr<std::vector<RunRow>> rows = store->ListRuns(sweep);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ((*rows)[1].lease_epoch, 3);
  EXPECT_EQ((*rows)[0].attempts, 1);
}

// mmrl resume / retry: the runs taken become pending with a new round
// (attempts 0, no error), each with a `retries` row keeping its earlier state;
// done runs are never touched; nothing to take is FAILED_PRECONDITION and an
// unknown sweep NOT_FOUND, both writing nothing; a run committed after its
// retry counts every earlier attempt in its provenance row.
TEST_F(ResultsStoreTest, RequeueRunsStartsANewRoundAndKeepsTheEarlierOne) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const int64_t sweep = MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a"), b = RunId(raw, "b"), c = RunId(raw, "c");
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{Result(a, 2, 1)}).ok());
  ASSERT_TRUE(store->RecordLeases(std::vector<LeaseRecord>{{b, 1}, {c, 1}}).ok());
  ASSERT_TRUE(store->RequeueRun(b, 2).ok());
  ASSERT_TRUE(store->FailRun(b, "lease expired 2 time(s)").ok());
  ASSERT_TRUE(store->CancelRuns(sweep).ok());  // c
  using Requeue = ResultsStore::Requeue;
  EXPECT_TRUE(absl::IsNotFound(store->RequeueRuns("nope", Requeue::kRetry).status()));

  absl::StatusOr<std::vector<RunRow>> retried = store->RequeueRuns("s", Requeue::kRetry, true);
  ASSERT_TRUE(retried.ok()) << retried.status();
  ASSERT_EQ(retried->size(), 1u);
  EXPECT_EQ((*retried)[0].run_id, b);
  EXPECT_EQ((*retried)[0].status, "pending");
  EXPECT_EQ((*retried)[0].plan.config_json, Plan("b", 2).config_json);
  EXPECT_EQ(raw.Text("SELECT status || attempts || coalesce(error, '-') || "
                     "coalesce(finished_at, '-') FROM runs WHERE run_key = 'b'"),
            "pending0--");
  EXPECT_EQ(raw.Text("SELECT retry || command || status || attempts || error || "
                     "(finished_at IS NOT NULL) FROM retries WHERE run_id = " +
                     std::to_string(b)),
            "1retryfailed2lease expired 2 time(s)1");
  EXPECT_EQ(raw.Text("SELECT status FROM runs WHERE run_key = 'c'"), "cancelled");

  absl::StatusOr<std::vector<RunRow>> resumed = store->RequeueRuns("s", Requeue::kResume);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  ASSERT_EQ(resumed->size(), 1u);
  EXPECT_EQ((*resumed)[0].run_id, c);
  EXPECT_EQ(raw.Text("SELECT command || status FROM retries WHERE run_id = " + std::to_string(c)),
            "resumecancelled");
  EXPECT_EQ(raw.Text("SELECT status FROM runs WHERE run_key = 'a'"), "done");

  // Nothing left to take: refused, nothing written.
  const int64_t version = raw.Int("PRAGMA data_version");
  const absl::Status again = store->RequeueRuns("s", Requeue::kResume).status();
  EXPECT_EQ(again, absl::FailedPreconditionError(
                       "sweep 's' is not cancelled (3 runs: 1 done, 0 failed, 0 cancelled, 2 "
                       "queued): only a cancelled sweep resumes; `mmrl retry` re-queues failed "
                       "runs"));
  EXPECT_TRUE(absl::IsFailedPrecondition(store->RequeueRuns("s", Requeue::kRetry).status()));
  EXPECT_EQ(raw.Int("PRAGMA data_version"), version);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM retries"), 2);

  // b fails again (one expired lease, then failed) and is retried: its
  // second round; committed, its provenance attempt counts all three.
  ASSERT_TRUE(store->RequeueRun(b, 1).ok());
  ASSERT_TRUE(store->FailRun(b, "again").ok());
  ASSERT_TRUE(store->RequeueRuns("s", Requeue::kRetry).ok());
  EXPECT_EQ(raw.Text("SELECT group_concat(retry || ':' || attempts || ':' || error, ' ') FROM "
                     "(SELECT * FROM retries WHERE run_id = " +
                     std::to_string(b) + " ORDER BY retry)"),
            "1:2:lease expired 2 time(s) 2:1:again");
  RunResult rb = Result(b, 2, 1);
  rb.provenance.process = std::make_shared<ProcessProvenance>();
  ASSERT_TRUE(store->CommitRuns(std::vector<RunResult>{rb}).ok());
  EXPECT_EQ(raw.Int("SELECT attempt FROM provenance WHERE run_id = " + std::to_string(b)), 4);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM pragma_foreign_key_check"), 0);
}

TEST_F(ResultsStoreTest, RunBatchIsolatesFailedOps) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a"), b = RunId(raw, "b");
  const std::vector<RunResult> ra = {Result(a, 2, 1)};
  const std::vector<RunResult> rb_wrong = {Result(b, 5, 1)};  // b requested 2 trials
  const std::vector<ResultsStore::Op> ops = {
      [&](ResultsStore& s) { return s.CommitRuns(ra); },
      [&](ResultsStore& s) { return s.CommitRuns(rb_wrong); },
      [&](ResultsStore& s) { return s.CommitRuns(ra); },  // already done in this batch
  };
  std::vector<absl::Status> results;
  ASSERT_TRUE(store->RunBatch(ops, &results).ok());
  ASSERT_EQ(results.size(), 3u);
  EXPECT_TRUE(results[0].ok()) << results[0];
  EXPECT_TRUE(absl::IsInvalidArgument(results[1])) << results[1];
  EXPECT_TRUE(absl::IsFailedPrecondition(results[2])) << results[2];
  EXPECT_EQ(raw.Int("SELECT count(*) FROM trials"), 2);
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'done'"), 1);
}

// A failed write says why by SQLite's result code: a duplicate snapshot key is
// the write's own data; a store that is full (PRAGMA max_page_count, as a
// full disk) cannot write whatever is written, and raising the limit lets the
// same write through.
TEST_F(ResultsStoreTest, FailedWritesAreClassifiedByTheirResultCode) {
  std::unique_ptr<ResultsStore> store = OpenStore();
  ASSERT_NE(store, nullptr);
  MakeSweep(*store, /*trials_a=*/5);
  RawDb raw(path_);
  const int64_t a = RunId(raw, "a");
  std::vector<RunResult> dup = {Result(a, 5, 4)};
  ASSERT_FALSE(dup[0].snapshots.empty());
  dup[0].snapshots.push_back(dup[0].snapshots[0]);  // the same (trial, module, kind) twice
  const absl::Status constraint = store->CommitRuns(dup);
  ASSERT_FALSE(constraint.ok());
  ASSERT_TRUE(SqliteResultCode(constraint).has_value()) << constraint;
  EXPECT_EQ(*SqliteResultCode(constraint) & 0xff, SQLITE_CONSTRAINT) << constraint;
  EXPECT_EQ(ClassifyWriteFailure(constraint), WriteFailure::kData) << constraint;
  EXPECT_EQ(raw.Int("SELECT count(*) FROM snapshots"), 0);

  // Full: no page more than the store has now.
  ASSERT_TRUE(store->LimitSize(1).ok());
  std::vector<RunResult> many = {Result(a, 5, 4)};
  many[0].snapshots.resize(200, many[0].snapshots[0]);
  for (size_t i = 0; i < many[0].snapshots.size(); ++i) {
    many[0].snapshots[i].module = static_cast<int>(i);
    many[0].snapshots[i].values.assign(512, 0.25);
  }
  const absl::Status full = store->CommitRuns(many);
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(SqliteResultCode(full).value_or(0) & 0xff, SQLITE_FULL) << full;
  EXPECT_EQ(ClassifyWriteFailure(full), WriteFailure::kStore) << full;
  EXPECT_TRUE(absl::IsResourceExhausted(full)) << full;
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'done'"), 0);
  // In a batch the full write fails alone or takes the batch with it; never
  // is an op reported failed that committed.
  std::vector<absl::Status> results;
  const std::vector<ResultsStore::Op> ops = {
      [&](ResultsStore& s) { return s.CommitRuns(many); },
      [&](ResultsStore& s) { return s.ProbeWrite(); },
  };
  const absl::Status batch = store->RunBatch(ops, &results);
  if (batch.ok()) {
    ASSERT_EQ(results.size(), 2u);
    EXPECT_EQ(ClassifyWriteFailure(results[0]), WriteFailure::kStore) << results[0];
  } else {
    EXPECT_EQ(ClassifyWriteFailure(batch), WriteFailure::kStore) << batch;
  }
  EXPECT_EQ(raw.Int("SELECT count(*) FROM runs WHERE status = 'done'"), 0);

  // Space returns.
  ASSERT_TRUE(store->LimitSize(0).ok());
  ASSERT_TRUE(store->CommitRuns(many).ok());
  EXPECT_TRUE(store->ProbeWrite().ok());
  EXPECT_EQ(raw.Int("SELECT count(*) FROM snapshots"), 200);
  // Neither a status from elsewhere nor OK is a SQLite failure.
  EXPECT_EQ(ClassifyWriteFailure(absl::OkStatus()), WriteFailure::kNone);
  EXPECT_EQ(ClassifyWriteFailure(absl::UnavailableError("store writer stopped")),
            WriteFailure::kNotRun);
  EXPECT_EQ(ClassifyWriteFailure(absl::FailedPreconditionError("run 1 is already done")),
            WriteFailure::kData);
  EXPECT_FALSE(SqliteResultCode(absl::ResourceExhaustedError("database or disk is full")));
}

}  // namespace
}  // namespace mmrl::store
