// Helpers shared by the report tests that read a real SQLite store:
// one-value SQL queries, a scorecard row by its claim text, the CLI that
// writes the store, one section of the page.
#pragma once

#include <sqlite3.h>

#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/cli.h"
#include "dashboard/analysis.h"

namespace mmrl::dashboard::testing {

// Runs `sql` (any statements) on `db`; a failure is a test failure.
inline void Sql(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  char* message = nullptr;
  EXPECT_EQ(sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &message), SQLITE_OK)
      << (message ? message : "") << " in " << sql;
  sqlite3_free(message);
  sqlite3_close(h);
}

// The first column of the first row of a read-only query.
inline double SqlDouble(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
  const double v = sqlite3_column_double(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

// The scorecard row whose claim contains `text`, or nullptr.
inline const ClaimResult* Claim(const std::vector<ClaimResult>& claims, const std::string& text) {
  for (const ClaimResult& c : claims) {
    if (c.claim.find(text) != std::string::npos) return &c;
  }
  return nullptr;
}

// Runs `mmrl ARGS...` in-process; its stderr in *err.
inline int Cli(const std::vector<std::string>& args, std::string* err) {
  std::ostringstream out, e;
  const int code = cli::Main(args, out, e);
  *err = e.str();
  return code;
}

// The HTML of one <section id="..."> of a page ("" if absent).
inline std::string Section(const std::string& html, const std::string& id) {
  const size_t start = html.find("<section id=\"" + id + "\">");
  if (start == std::string::npos) return "";
  return html.substr(start, html.find("</section>", start) - start);
}

}  // namespace mmrl::dashboard::testing
