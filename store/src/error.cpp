#include "snowsph/store/error.hpp"

#include <sqlite3.h>

#include <utility>

namespace snowsph::store {

namespace {
// The SQL goes into what() because a log line is usually all one gets to see of a failure.
std::string compose(const std::string& message, const std::string& sql) {
    // Appended piecewise: GCC 12 at -O3 gives a false -Wrestrict for chained operator+ on strings.
    std::string out = message;
    if (!sql.empty()) out.append(" [SQL: ").append(sql).append("]");
    return out;
}
}  // namespace

StoreError::StoreError(const std::string& message, int sqlite_code, std::string sql)
    : std::runtime_error(compose(message, sql)), code_(sqlite_code), sql_(std::move(sql)) {}

bool StoreError::is_constraint() const noexcept { return (code_ & 0xff) == SQLITE_CONSTRAINT; }

}  // namespace snowsph::store
