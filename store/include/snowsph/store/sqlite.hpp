#pragma once
// Thin RAII wrappers over the SQLite C API. sqlite3.h stays out of this header (forward
// declarations only) so users of the store do not depend on SQLite's macros.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;

namespace snowsph::store {

struct ConnectionOptions {
    // How long a statement waits for another connection's write lock before failing with
    // SQLITE_BUSY. Several JobStores (threads or processes) share one file, so this must be > 0.
    int busy_timeout_ms = 5000;
};

// One sqlite3* handle. Opens (creating if missing) with WAL journal, busy_timeout and
// foreign_keys=ON. Not thread-safe by itself: use from one thread at a time (JobStore locks).
class Connection {
public:
    explicit Connection(const std::string& path, ConnectionOptions options = {});
    ~Connection();
    Connection(Connection&& other) noexcept;
    Connection& operator=(Connection&& other) noexcept;
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;

    // Runs one or more ';'-separated statements whose results are not needed.
    void exec(const std::string& sql);
    // Rows changed by the most recent INSERT/UPDATE/DELETE on this connection.
    int64_t changes() const noexcept;
    // "wal" normally; "memory" for ":memory:" databases, which cannot use WAL.
    const std::string& journal_mode() const noexcept { return journal_mode_; }
    const std::string& path() const noexcept { return path_; }
    sqlite3* handle() const noexcept { return db_; }

private:
    std::string enable_wal(int busy_timeout_ms);
    void close() noexcept;
    sqlite3* db_ = nullptr;
    std::string path_;
    std::string journal_mode_;
};

// One prepared statement. Indices: bind() is 1-based (as in SQLite), column_*() 0-based.
// The Connection must outlive the Statement.
class Statement {
public:
    Statement(Connection& conn, std::string sql);
    ~Statement();
    Statement(Statement&& other) noexcept;
    Statement& operator=(Statement&& other) noexcept;
    Statement(const Statement&) = delete;
    Statement& operator=(const Statement&) = delete;

    void bind(int index, int64_t value);
    void bind(int index, int value) { bind(index, static_cast<int64_t>(value)); }
    void bind(int index, double value);  // NaN is stored as NULL (SQLite has no NaN)
    void bind(int index, std::string_view value);
    void bind(int index, const std::optional<double>& value);
    void bind_null(int index);
    // Binds NULL for an empty string: the records use "" for SQL NULL.
    void bind_text_or_null(int index, std::string_view value);

    // Returns true when a row is available, false when the statement is done. Throws on error.
    bool step();
    // Steps until done, discarding rows (INSERT/UPDATE/DELETE without RETURNING).
    void run();
    // Makes the statement reusable and clears all bindings.
    void reset() noexcept;

    int column_count() const noexcept;
    bool column_is_null(int col) const noexcept;
    int64_t column_int64(int col) const noexcept;
    double column_double(int col) const noexcept;           // NULL reads as 0.0
    std::string column_text(int col) const;                  // NULL reads as ""
    std::optional<double> column_optional_double(int col) const noexcept;
    const std::string& sql() const noexcept { return sql_; }

private:
    void check_bind(int rc) const;
    void finalize() noexcept;
    sqlite3* db_ = nullptr;
    sqlite3_stmt* stmt_ = nullptr;
    std::string sql_;
};

enum class TransactionMode {
    Deferred,   // BEGIN: takes the write lock lazily (read-only or single-writer use)
    Immediate,  // BEGIN IMMEDIATE: takes the write lock now, waiting busy_timeout for it; use for
                // every read-then-write transaction, otherwise a lock upgrade can fail with BUSY
};

// Rolls back in its destructor unless commit() was called (same contract as SQLiteCpp).
class Transaction {
public:
    explicit Transaction(Connection& conn, TransactionMode mode = TransactionMode::Deferred);
    ~Transaction();
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;

    void commit();

private:
    Connection& conn_;
    bool done_ = false;
};

}  // namespace snowsph::store
