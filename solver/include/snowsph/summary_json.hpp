// summary.json: what a run did and measured, for people and for the service's results.
#pragma once
#include <filesystem>

#include <nlohmann/json.hpp>

#include "snowsph/run.hpp"
#include "snowsph/scene.hpp"

namespace snowsph {

nlohmann::json run_summary(const Scene& scene, const RunResult& r, int threads);

// Writes JSON to a temporary name and renames it into place. Non-finite numbers are written as null
// (nlohmann does so), so no NaN ever reaches a stored result.
void write_json_file(const std::filesystem::path& file, const nlohmann::json& j);

}  // namespace snowsph
