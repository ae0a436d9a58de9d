#include "server/store/tables.h"

#include "absl/strings/str_cat.h"

namespace mmrl::store {
namespace {

// Debian's Abseil is built with its own absl::string_view (not std's), so
// std::string_view has to be adapted before it goes into absl::StrCat.
absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }

// What every migration step relies on, checked when this file compiles: a
// table's columns come in the order of the versions that added them (ALTER
// TABLE ADD COLUMN appends), none older than its table, and a column added to
// an existing table can be added (no key, a default where NOT NULL).
constexpr bool Contains(std::string_view text, std::string_view part) {
  return text.find(part) != std::string_view::npos;
}
constexpr bool DeclarationsAreMigratable() {
  for (const TableDef* table : kTables) {
    if (table->since < 1 || table->since > kSchemaVersion) return false;
    int previous = table->since;
    for (const ColumnDef& c : table->columns) {
      if (c.since < previous || c.since > kSchemaVersion) return false;
      previous = c.since;
      if (c.since > table->since) {
        if (Contains(c.constraint, "PRIMARY KEY") || Contains(c.constraint, "UNIQUE")) return false;
        if (Contains(c.constraint, "NOT NULL") && !Contains(c.constraint, "DEFAULT")) return false;
      }
    }
    for (const IndexDef& index : table->indexes) {
      if (index.since < table->since || index.since > kSchemaVersion) return false;
    }
  }
  return true;
}
static_assert(DeclarationsAreMigratable(),
              "tables.h: columns must be in version order and addable by ALTER TABLE");

std::string IndexSql(const TableDef& table, const IndexDef& index) {
  return absl::StrCat("CREATE ", index.unique ? "UNIQUE " : "", "INDEX ", Sv(index.name), " ON ",
                      Sv(table.name), "(", Sv(index.columns), ");\n");
}

std::string ColumnSql(const ColumnDef& c) {
  std::string sql = absl::StrCat(Sv(c.name), " ", Sv(c.type));
  if (!c.constraint.empty()) absl::StrAppend(&sql, " ", Sv(c.constraint));
  return sql;
}

}  // namespace

std::string CreateTableSql(const TableDef& table, int version) {
  std::string sql = absl::StrCat("CREATE TABLE ", Sv(table.name), "(");
  const char* sep = "\n  ";
  for (const ColumnDef& c : table.columns) {
    if (c.since > version) continue;
    absl::StrAppend(&sql, sep, ColumnSql(c));
    sep = ",\n  ";
  }
  if (!table.primary_key.empty())
    absl::StrAppend(&sql, sep, "PRIMARY KEY(", Sv(table.primary_key), ")");
  if (!table.unique.empty()) absl::StrAppend(&sql, sep, "UNIQUE(", Sv(table.unique), ")");
  if (!table.references.empty()) {
    const std::string_view ref = table.references;
    const size_t space = ref.find(' ');
    absl::StrAppend(&sql, sep, "FOREIGN KEY(", Sv(ref.substr(0, space)), ")",
                    Sv(ref.substr(space)));
  }
  absl::StrAppend(&sql, "\n)", table.without_rowid ? " WITHOUT ROWID" : "", ";\n");
  for (const IndexDef& index : table.indexes) {
    if (index.since <= version) sql += IndexSql(table, index);
  }
  return sql;
}

std::string CreateViewSql(const ViewDef& view) {
  return absl::StrCat("CREATE VIEW ", Sv(view.name), " AS\n", Sv(view.select), ";\n");
}

std::string CreateSchemaSql() {
  std::string sql;
  for (const TableDef* table : kTables) sql += CreateTableSql(*table);
  for (const ViewDef& view : Views()) sql += CreateViewSql(view);
  return sql;
}

std::string MigrationSql(int to_version) {
  std::string sql;
  for (const TableDef* table : kTables) {
    if (table->since == to_version) {
      sql += CreateTableSql(*table, to_version);
      continue;
    }
    if (table->since > to_version) continue;
    for (const ColumnDef& c : table->columns) {
      if (c.since == to_version) {
        absl::StrAppend(&sql, "ALTER TABLE ", Sv(table->name), " ADD COLUMN ", ColumnSql(c), ";\n");
      }
    }
    for (const IndexDef& index : table->indexes) {
      if (index.since == to_version) sql += IndexSql(*table, index);
    }
  }
  for (const ViewDef& view : Views()) {
    if (view.since == to_version) sql += CreateViewSql(view);
  }
  return sql;
}

std::string InsertSql(const TableDef& table, int rows, std::string_view verb) {
  std::string sql =
      absl::StrCat(Sv(verb), " INTO ", Sv(table.name), "(", ColumnList(table), ") VALUES");
  // With several rows, ?1 (the first column) is shared by all of them.
  size_t next = rows > 1 ? 2 : 1;
  for (int r = 0; r < rows; ++r) {
    absl::StrAppend(&sql, r == 0 ? "" : ",", "(");
    for (size_t c = 0; c < table.columns.size(); ++c) {
      const size_t param = rows > 1 && c == 0 ? 1 : next++;
      absl::StrAppend(&sql, c == 0 ? "" : ", ", "?", param);
    }
    sql += ')';
  }
  return sql;
}

std::string ColumnList(const TableDef& table, std::string_view prefix) {
  std::string list;
  for (size_t i = 0; i < table.columns.size(); ++i) {
    absl::StrAppend(&list, i == 0 ? "" : ", ", Sv(prefix), Sv(table.columns[i].name));
  }
  return list;
}

}  // namespace mmrl::store
