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
#include <string_view>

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
// A run's identity (runs.identity, schema v7): FNV-1a 64 of its resolved
// configuration JSON (seed and trials included), 16 hex digits.
std::string RunIdentity(std::string_view config_json);
// The v7 data step (Migrate runs it after v7's tables and columns): every
// run gets its identity; runs of one identity become one, linked from every
// sweep that planned one of them (sweep_runs). The run kept is the lowest
// run id that is done (else the lowest); a twin is merged into it (its sweep
// linked to the kept run, its rows deleted) when it is not done or its trials
// and module rows are identical, and kept apart otherwise (identity NULL:
// another build's numerics, linked from its own sweep). Returns what it did,
// for the migration's message.
struct Collapsed {
  int64_t merged = 0;      // twins merged into a kept run
  int64_t kept_apart = 0;  // twins whose trials differ
};
absl::StatusOr<Collapsed> CollapseRunsByIdentity(Db& db);
// WAL (required, except for an in-memory database), synchronous=NORMAL,
// in-memory temporary storage, foreign keys not enforced by SQLite (the store
// keeps them).
absl::Status ConfigureConnection(Db& db);

}  // namespace mmrl::store
