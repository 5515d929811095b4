#pragma once
// Schema versioning through PRAGMA user_version: 0 is an empty database, each migration step
// moves it up by one. The SQL is kept plain so it can move to PostgreSQL later.
#include "snowsph/store/sqlite.hpp"

namespace snowsph::store {

inline constexpr int kSchemaVersion = 1;

// PRAGMA user_version of the open database.
int schema_version(Connection& conn);

// Brings the database up to kSchemaVersion, all steps in one BEGIN IMMEDIATE transaction (so
// concurrent openers of a fresh file do not race, and a failed step leaves the file untouched).
// Throws StoreError when the file's version is newer than kSchemaVersion.
void migrate(Connection& conn);

}  // namespace snowsph::store
