// summary.json: what a run did and measured, for people and for the service's results.
#pragma once
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "snowsph/run.hpp"
#include "snowsph/scene.hpp"

namespace snowsph {

nlohmann::json run_summary(const Scene& scene, const RunResult& r, int threads);

// The OpenMP wait policy a timing was taken under, as the summary records it: the environment's
// OMP_WAIT_POLICY, or "unset" (libgomp's default: spin a while, then sleep).
std::string omp_wait_policy();

// Writes JSON to a temporary name and renames it into place. Non-finite numbers are written as null
// (nlohmann does so), so no NaN ever reaches a stored result.
void write_json_file(const std::filesystem::path& file, const nlohmann::json& j);

}  // namespace snowsph
