#include "snowsph/store/schema.hpp"

#include <string>

#include "snowsph/store/error.hpp"

namespace snowsph::store {

namespace {

// kMigrations[i] takes the schema from version i to i + 1. Never edit a released step; append.
//
// Portability: plain types (TEXT/REAL/INTEGER), CHECK, REFERENCES ... ON DELETE CASCADE and
// composite primary keys mean the same in PostgreSQL. Timestamps are fixed-width ISO-8601 TEXT so
// they sort as text in both (PostgreSQL could switch to timestamptz). The only SQLite-specific
// piece is in JobStore::claim_next (BEGIN IMMEDIATE); there PostgreSQL would use
// `SELECT ... FOR UPDATE SKIP LOCKED`.
const char* const kMigrations[] = {
    // 0 -> 1: initial schema.
    R"sql(
CREATE TABLE jobs (
    id                  TEXT PRIMARY KEY,
    scenario_submitted  TEXT NOT NULL,
    scenario_normalised TEXT NOT NULL,
    status              TEXT NOT NULL
                        CHECK (status IN ('accepted','running','successful','failed','dismissed')),
    progress            REAL NOT NULL DEFAULT 0 CHECK (progress >= 0 AND progress <= 100),
    message             TEXT NOT NULL DEFAULT '',
    created             TEXT NOT NULL,
    started             TEXT,
    finished            TEXT,
    updated             TEXT NOT NULL,
    attempts            INTEGER NOT NULL DEFAULT 0,
    error               TEXT,
    idempotency_key     TEXT UNIQUE,
    sim_time_s          REAL,
    steps               INTEGER NOT NULL DEFAULT 0,
    wall_s              REAL,
    eta_s               REAL,
    results_json        TEXT
);
-- The queue scan (claim_next, queue_length) and the listing order.
CREATE INDEX jobs_status_created ON jobs (status, created, id);
CREATE INDEX jobs_created ON jobs (created, id);

CREATE TABLE metrics (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    name   TEXT NOT NULL,
    value  REAL,            -- NULL stands for NaN
    unit   TEXT NOT NULL DEFAULT '',
    PRIMARY KEY (job_id, name)
);

-- Long format (one row per time and quantity) so any case's quantities fit without DDL.
CREATE TABLE series (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    t_s    REAL NOT NULL,
    name   TEXT NOT NULL,
    value  REAL             -- NULL stands for NaN
);
CREATE INDEX series_job_name_t ON series (job_id, name, t_s);

CREATE TABLE artifacts (
    job_id   TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    kind     TEXT NOT NULL,
    rel_path TEXT NOT NULL,
    bytes    INTEGER NOT NULL,
    sha256   TEXT NOT NULL,
    PRIMARY KEY (job_id, rel_path)
);
)sql",
};

static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kSchemaVersion,
              "one migration step per schema version");

void refuse_if_newer(int version) {
    if (version > kSchemaVersion) {
        // Running old code on a newer file could silently corrupt it; better to stop here.
        throw StoreError("database schema version " + std::to_string(version) +
                         " is newer than this snowsph (knows up to " +
                         std::to_string(kSchemaVersion) + ")");
    }
}

}  // namespace

int schema_version(Connection& conn) {
    Statement st(conn, "PRAGMA user_version");
    return st.step() ? static_cast<int>(st.column_int64(0)) : 0;
}

void migrate(Connection& conn) {
    // Fast path without the write lock: an up-to-date file is the common case.
    int version = schema_version(conn);
    refuse_if_newer(version);
    if (version == kSchemaVersion) return;

    Transaction tx(conn, TransactionMode::Immediate);
    // Re-read under the lock: another connection may have migrated while we waited for it.
    version = schema_version(conn);
    refuse_if_newer(version);
    for (; version < kSchemaVersion; ++version) conn.exec(kMigrations[version]);
    // user_version lives in the database header and is written by this same transaction, so a
    // failed step leaves both the tables and the version as they were.
    conn.exec("PRAGMA user_version = " + std::to_string(kSchemaVersion));
    tx.commit();
}

}  // namespace snowsph::store
