#pragma once
// The one exception type of the store: callers (the service) catch a single type and can still tell
// constraint violations apart from I/O or busy errors through the SQLite code.
#include <stdexcept>
#include <string>

namespace snowsph::store {

class StoreError : public std::runtime_error {
public:
    // sqlite_code: SQLite extended result code, or 0 when the error did not come from SQLite
    // (file I/O, schema version refusal). sql: the statement that failed, appended to what().
    explicit StoreError(const std::string& message, int sqlite_code = 0, std::string sql = {});

    int sqlite_code() const noexcept { return code_; }
    const std::string& sql() const noexcept { return sql_; }
    // True for UNIQUE / PRIMARY KEY / CHECK / FOREIGN KEY / NOT NULL failures.
    bool is_constraint() const noexcept;

private:
    int code_;
    std::string sql_;
};

}  // namespace snowsph::store
