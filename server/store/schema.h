// The results database's schema and connection setup, for ResultsStore::Open
// (the schema itself is documented in results_store.h and README.md).
//
// The tables are declared in tables.h, which generates the SQL: a fresh file
// gets every table at kSchemaVersion, a database at version v >= 1 the steps
// v+1..kSchemaVersion, in one transaction with PRAGMA user_version set in the
// same transaction. To change the schema: see tables.h.
//
// Thread safety: functions of one connection, used from one thread.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/store/sqlite.h"

namespace mmrl::store {

// What an existing file holds, read before anything is changed.
struct SchemaState {
  int64_t user_version = 0;
  int64_t objects = 0;  // tables, indexes, ... in sqlite_schema
};

// Reads the state; a file that is not SQLite is FAILED_PRECONDITION.
absl::StatusOr<SchemaState> ReadSchemaState(Db& db);
// Refuses a newer or invalid schema version, or a foreign database (objects
// but no version), with FAILED_PRECONDITION naming `path`.
absl::Status CheckSchemaState(const SchemaState& state, const std::string& path);
// Brings the schema from `before` (checked) to kSchemaVersion, re-reading the
// version under the write lock (another process may have migrated the file).
absl::Status Migrate(Db& db, const SchemaState& before);
// WAL (required, except for an in-memory database), synchronous=NORMAL,
// in-memory temporary storage, foreign keys not enforced by SQLite (the store
// keeps them).
absl::Status ConfigureConnection(Db& db);

}  // namespace mmrl::store
