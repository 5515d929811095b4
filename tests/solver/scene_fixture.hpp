// Helpers for physics tests: load a shipped scene, patch it (JSON merge patch), run it.
#pragma once
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "snowsph/run.hpp"
#include "snowsph/scene_json.hpp"

namespace snowsph::test {

// A fresh, empty folder under the system's temp dir, unique to this process, removed with the object (the
// tests once left one folder per run behind: ~750 in /tmp over a few days).
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / ("snowsph-test-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;  // (a destructor does not throw; a folder left behind is harmless)
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  operator const std::filesystem::path&() const { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& p) const { return path_ / p; }

 private:
  std::filesystem::path path_;
};

inline ScratchDir temp_dir(const std::string& name) { return ScratchDir(name); }

// A shipped scene's JSON, as written.
inline nlohmann::json scene_doc(const std::string& name) {
  std::ifstream f(std::string(SNOWSPH_SCENES) + "/" + name);
  return nlohmann::json::parse(f);
}

inline Scene load_scene(const std::string& name, const nlohmann::json& patch = nlohmann::json::object()) {
  nlohmann::json doc = scene_doc(name);
  doc.merge_patch(patch);
  const SceneLoad l = parse_scene(doc);
  if (!l.ok()) throw std::runtime_error(name + ": " + format_violations(l.violations));
  return *l.scene;
}

// Value of series column `name` at time t by linear interpolation.
inline double series_at(const std::vector<NamedValues>& rows, const std::string& name, double t) {
  auto col = [&](const NamedValues& r) {
    for (const auto& [k, v] : r)
      if (k == name) return v;
    throw std::runtime_error("no series column " + name);
  };
  for (std::size_t k = 0; k + 1 < rows.size(); ++k) {
    const double t0 = rows[k][0].second, t1 = rows[k + 1][0].second;
    if (t >= t0 && t <= t1) return col(rows[k]) + (col(rows[k + 1]) - col(rows[k])) * (t - t0) / (t1 - t0);
  }
  throw std::runtime_error("time outside the series");
}

}  // namespace snowsph::test
