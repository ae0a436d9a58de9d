// The store owns the schema: no SQL text and no SQLite call in the C++ sources
// outside server/store/, except `mmrl query`'s pass-through of its user's SQL
// (client/farm_commands_query.cc). Tests may keep raw SQL to inspect or
// corrupt stores. Everything else reads through store::ResultsReader and
// writes through store::ResultsStore.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace mmrl::store {
namespace {

// Statements over the store's tables as they would be written in C++ strings
// (SQL keywords in upper case, as everywhere in this code), and SQLite's API.
const std::regex& SqlPattern() {
  static const std::regex pattern(
      R"(\b(SELECT\s|INSERT\s+(OR\s+[A-Z]+\s+)?INTO\b|CREATE\s+(TABLE|INDEX)\b|UPDATE\s+\w+\s+SET\b|)"
      R"(DELETE\s+FROM\b|ALTER\s+TABLE\b|DROP\s+TABLE\b|PRAGMA\s)|sqlite3_\w+\s*\(|<sqlite3\.h>)");
  return pattern;
}

// "path:line: text" of every line of `path` that holds SQL.
std::vector<std::string> SqlLines(const std::filesystem::path& path, const std::string& name) {
  std::ifstream in(path);
  std::vector<std::string> hits;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (std::regex_search(line, SqlPattern()))
      hits.push_back(name + ":" + std::to_string(n) + ": " + line);
  }
  return hits;
}

TEST(SqlOwnershipTest, PatternFindsSqlAndSqliteCalls) {
  for (const std::string text :
       {"db.Prepare(\"SELECT name FROM sweeps\")", "\"INSERT INTO trials(run_id) VALUES(?1)\"",
        "\"INSERT OR FAIL INTO trials\"", "CREATE TABLE x(y)", "\"UPDATE runs SET status = 1\"",
        "db.QueryInt64(\"PRAGMA user_version\")", "sqlite3_open_v2(path, &db, 0, nullptr);",
        "#include <sqlite3.h>"}) {
    EXPECT_TRUE(std::regex_search(text, SqlPattern())) << text;
  }
  for (const std::string text : {"// selects the runs", "reader->DoneRuns(sweep)", "UpdateRuns(x)",
                                 "store::ResultsReader::Open(db)"}) {
    EXPECT_FALSE(std::regex_search(text, SqlPattern())) << text;
  }
}

TEST(SqlOwnershipTest, NoSqlOutsideTheStore) {
  const std::filesystem::path root = MMRL_SOURCE_DIR;
  // Where SQL may be: the store itself, and `mmrl query`, which passes its
  // user's statement through (and names SELECT in its help).
  const std::set<std::string> allowed_dirs = {"server/store", "tests"};
  const std::set<std::string> allowed_files = {"client/farm_commands_query.cc"};
  std::vector<std::string> hits;
  int scanned = 0;
  for (const char* top : {"base", "bench", "checks", "client", "core", "dashboard", "proto",
                          "runner", "server", "worker"}) {
    for (const auto& entry : std::filesystem::recursive_directory_iterator(root / top)) {
      const std::filesystem::path& p = entry.path();
      if (!entry.is_regular_file() || (p.extension() != ".cc" && p.extension() != ".h")) continue;
      const std::string name = std::filesystem::relative(p, root).generic_string();
      bool allowed = allowed_files.count(name) > 0;
      for (const std::string& dir : allowed_dirs)
        allowed = allowed || name.rfind(dir + "/", 0) == 0;
      ++scanned;
      if (allowed) continue;
      for (std::string& hit : SqlLines(p, name)) hits.push_back(std::move(hit));
    }
  }
  EXPECT_GT(scanned, 100);
  std::ostringstream list;
  for (const std::string& hit : hits) list << "  " << hit << "\n";
  EXPECT_TRUE(hits.empty()) << "SQL outside server/store/ (read through store::ResultsReader, "
                               "write through store::ResultsStore, declare tables in "
                               "server/store/tables.h):\n"
                            << list.str();
}

}  // namespace
}  // namespace mmrl::store
