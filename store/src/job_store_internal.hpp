#pragma once
// Pieces shared by job_store.cpp and job_store_admin.cpp (split only to keep files short).
#include <optional>
#include <string>
#include <vector>

#include "snowsph/store/job_store.hpp"
#include "snowsph/store/sqlite.hpp"

namespace snowsph::store::detail {

// Column list of every query that produces JobRecords; read_job() depends on this order.
inline constexpr const char* kJobColumns =
    "id, scenario_submitted, scenario_normalised, status, progress, message, created, started, "
    "finished, updated, attempts, error, idempotency_key, sim_time_s, steps, wall_s, eta_s, "
    "results_json";

JobRecord read_job(const Statement& st);
// Steps through all rows (needed for RETURNING before COMMIT) and collects them.
std::vector<JobRecord> read_jobs(Statement& st);

}  // namespace snowsph::store::detail
