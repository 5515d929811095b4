#include "snowsph/store/sqlite.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "snowsph/store/error.hpp"

namespace snowsph::store {

namespace {
[[noreturn]] void throw_db(sqlite3* db, int rc, const std::string& sql) {
    const char* msg = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    throw StoreError(msg != nullptr ? msg : "unknown SQLite error", rc, sql);
}
}  // namespace

// ---- Connection -------------------------------------------------------------------------------

Connection::Connection(const std::string& path, ConnectionOptions options) : path_(path) {
    const int rc = sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                                   nullptr);
    if (rc != SQLITE_OK) {
        // Even a failed open may allocate a handle, which carries the message and must be closed.
        const std::string msg = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
        close();
        throw StoreError("cannot open database '" + path + "': " + msg, rc);
    }
    try {
        // Extended codes tell e.g. SQLITE_CONSTRAINT_UNIQUE from other constraint failures.
        sqlite3_extended_result_codes(db_, 1);
        // The timeout must be set before journal_mode, which itself may wait for a lock.
        sqlite3_busy_timeout(db_, options.busy_timeout_ms);
        // Off by default in SQLite; the cascades from jobs to their rows depend on it. It is a
        // per-connection setting and a no-op inside a transaction, hence here.
        exec("PRAGMA foreign_keys = ON");
        Statement fk(*this, "PRAGMA foreign_keys");
        if (!fk.step() || fk.column_int64(0) != 1) {
            throw StoreError("this SQLite build does not enforce foreign keys");
        }
        // WAL: readers do not block the writer and vice versa, which the HTTP threads need while
        // workers write progress. synchronous stays at its FULL default: job state is precious.
        journal_mode_ = enable_wal(options.busy_timeout_ms);
    } catch (...) {
        close();
        throw;
    }
}

std::string Connection::enable_wal(int busy_timeout_ms) {
    // Switching a fresh file to WAL needs an exclusive lock, and SQLite reports SQLITE_BUSY for it
    // without consulting the busy handler. Several processes or threads opening a new database at
    // once hit exactly that, so retry here for as long as busy_timeout would have waited.
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(std::max(busy_timeout_ms, 0));
    for (;;) {
        try {
            Statement wal(*this, "PRAGMA journal_mode = WAL");
            return wal.step() ? wal.column_text(0) : std::string();
        } catch (const StoreError& e) {
            const bool busy = (e.sqlite_code() & 0xff) == SQLITE_BUSY ||
                              (e.sqlite_code() & 0xff) == SQLITE_LOCKED;
            if (!busy || std::chrono::steady_clock::now() >= deadline) throw;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
}

Connection::~Connection() { close(); }

Connection::Connection(Connection&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)),
      path_(std::move(other.path_)),
      journal_mode_(std::move(other.journal_mode_)) {}

Connection& Connection::operator=(Connection&& other) noexcept {
    if (this != &other) {
        close();
        db_ = std::exchange(other.db_, nullptr);
        path_ = std::move(other.path_);
        journal_mode_ = std::move(other.journal_mode_);
    }
    return *this;
}

void Connection::close() noexcept {
    // close_v2 defers the real close until leftover statements are finalized, instead of failing.
    if (db_ != nullptr) sqlite3_close_v2(std::exchange(db_, nullptr));
}

void Connection::exec(const std::string& sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
        const std::string msg = err != nullptr ? err : sqlite3_errstr(rc);
        sqlite3_free(err);
        throw StoreError(msg, sqlite3_extended_errcode(db_), sql);
    }
}

int64_t Connection::changes() const noexcept { return sqlite3_changes(db_); }

// ---- Statement --------------------------------------------------------------------------------

Statement::Statement(Connection& conn, std::string sql) : db_(conn.handle()), sql_(std::move(sql)) {
    const int rc = sqlite3_prepare_v2(db_, sql_.c_str(), static_cast<int>(sql_.size()), &stmt_,
                                      nullptr);
    if (rc != SQLITE_OK) throw_db(db_, rc, sql_);
    if (stmt_ == nullptr) throw StoreError("empty SQL statement", SQLITE_MISUSE, sql_);
}

Statement::~Statement() { finalize(); }

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(std::exchange(other.stmt_, nullptr)), sql_(std::move(other.sql_)) {}

Statement& Statement::operator=(Statement&& other) noexcept {
    if (this != &other) {
        finalize();
        db_ = other.db_;
        stmt_ = std::exchange(other.stmt_, nullptr);
        sql_ = std::move(other.sql_);
    }
    return *this;
}

void Statement::finalize() noexcept {
    if (stmt_ != nullptr) sqlite3_finalize(std::exchange(stmt_, nullptr));
}

void Statement::check_bind(int rc) const {
    if (rc != SQLITE_OK) throw_db(db_, rc, sql_);
}

void Statement::bind(int index, int64_t value) {
    check_bind(sqlite3_bind_int64(stmt_, index, value));
}

void Statement::bind(int index, double value) {
    // SQLite would turn NaN into NULL anyway; doing it explicitly documents the round trip.
    check_bind(std::isnan(value) ? sqlite3_bind_null(stmt_, index)
                                 : sqlite3_bind_double(stmt_, index, value));
}

void Statement::bind(int index, std::string_view value) {
    // TRANSIENT: SQLite copies, so the caller's buffer need not outlive the statement.
    check_bind(sqlite3_bind_text64(stmt_, index, value.data(), value.size(), SQLITE_TRANSIENT,
                                   SQLITE_UTF8));
}

void Statement::bind(int index, const std::optional<double>& value) {
    if (value) bind(index, *value);
    else bind_null(index);
}

void Statement::bind_null(int index) { check_bind(sqlite3_bind_null(stmt_, index)); }

void Statement::bind_text_or_null(int index, std::string_view value) {
    if (value.empty()) bind_null(index);
    else bind(index, value);
}

bool Statement::step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw_db(db_, rc, sql_);
}

void Statement::run() {
    while (step()) {
    }
}

void Statement::reset() noexcept {
    // sqlite3_reset repeats the last step's error code; that error has already been thrown.
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
}

int Statement::column_count() const noexcept { return sqlite3_column_count(stmt_); }

bool Statement::column_is_null(int col) const noexcept {
    return sqlite3_column_type(stmt_, col) == SQLITE_NULL;
}

int64_t Statement::column_int64(int col) const noexcept { return sqlite3_column_int64(stmt_, col); }

double Statement::column_double(int col) const noexcept { return sqlite3_column_double(stmt_, col); }

std::string Statement::column_text(int col) const {
    const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    if (text == nullptr) return {};
    return std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)));
}

std::optional<double> Statement::column_optional_double(int col) const noexcept {
    if (column_is_null(col)) return std::nullopt;
    return column_double(col);
}

// ---- Transaction ------------------------------------------------------------------------------

Transaction::Transaction(Connection& conn, TransactionMode mode) : conn_(conn) {
    conn_.exec(mode == TransactionMode::Immediate ? "BEGIN IMMEDIATE" : "BEGIN");
}

Transaction::~Transaction() {
    // Some errors (SQLITE_FULL, IOERR...) already roll back on their own; a second ROLLBACK would
    // only fail, so check whether a transaction is still open. Destructors must not throw.
    if (!done_ && sqlite3_get_autocommit(conn_.handle()) == 0) {
        sqlite3_exec(conn_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
}

void Transaction::commit() {
    conn_.exec("COMMIT");
    done_ = true;
}

}  // namespace snowsph::store
