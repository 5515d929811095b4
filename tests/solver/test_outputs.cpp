// Outputs of a run: VTK frames parse (header + appended block sizes), the .pvd lists them, series.csv and
// summary.json hold what the docs say.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

#include "scene_fixture.hpp"
#include "snowsph/summary_json.hpp"
#include "snowsph/vtk_writer.hpp"

using namespace snowsph;

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("snowsph-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Parses a .vtp written by write_vtp: every DataArray's appended block must have the announced size.
void check_vtp(const std::string& text, std::size_t expect_points) {
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex("NumberOfPoints=\"(\\d+)\"")));
  const std::size_t n = std::stoul(m[1]);
  EXPECT_EQ(n, expect_points);
  const std::size_t start = text.find("<AppendedData encoding=\"raw\">");
  ASSERT_NE(start, std::string::npos);
  const std::size_t data = text.find('_', start) + 1;
  const std::regex arr("<DataArray type=\"(\\w+)\" Name=\"(\\w+)\" NumberOfComponents=\"(\\d)\" format=\"appended\" offset=\"(\\d+)\"/>");
  std::size_t arrays = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(start), arr);
       it != std::sregex_iterator(); ++it, ++arrays) {
    const std::string type = (*it)[1];
    const std::size_t comps = std::stoul((*it)[3]), offset = std::stoul((*it)[4]);
    const std::size_t size = type == "Float32" || type == "UInt32" ? 4 : type == "UInt8" ? 1 : 8;
    std::uint64_t bytes = 0;
    std::memcpy(&bytes, text.data() + data + offset, sizeof bytes);
    EXPECT_EQ(bytes, n * comps * size) << (*it)[2];
  }
  EXPECT_EQ(arrays, 8u);  // velocity, density, pressure, kind, id, Points, connectivity, offsets
}
}  // namespace

TEST(Outputs, RunWritesParsableFramesSeriesAndSummary) {
  const Scene s = snowsph::test::load_scene("dambreak-2d.json", {{"end_time", 0.02},
                                                                 {"resolution", {{"dx", 0.05715 / 10}}},
                                                                 {"output", {{"interval", 0.005}, {"frame_interval", 0.01}}}});
  const auto dir = temp_dir("outputs");
  RunOptions opt;
  opt.out_dir = dir;
  const RunResult res = run_scene(s, opt);
  ASSERT_EQ(res.status, RunStatus::Completed);
  write_json_file(dir / "summary.json", run_summary(s, res, 1));

  ASSERT_GE(res.frames.size(), 3u);  // t = 0, 0.01, 0.02
  const std::string pvd = slurp(dir / "frames.pvd");
  for (const auto& f : res.frames) {
    EXPECT_NE(pvd.find(f), std::string::npos);
    check_vtp(slurp(dir / f), res.fluid_particles + res.boundary_particles);
  }
  const std::string csv = slurp(dir / "series.csv");
  EXPECT_EQ(csv.rfind("t_s,dt_s,steps,kinetic_energy_J,max_speed_m_s,density_ratio_min,density_ratio_max,front_m,front_Z", 0), 0u);
  const auto summary = nlohmann::json::parse(slurp(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "completed");
  EXPECT_EQ(summary["particles"]["fluid"], res.fluid_particles);
  EXPECT_GT(summary["time_step"]["governed_by"]["courant"].get<int>(), 0);
  EXPECT_TRUE(summary["metrics"].contains("front_Z"));
  // The wait policy the timing was taken under, as the environment says (libgomp read it at start-up;
  // changing it now changes only what the summary reports).
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  const std::string saved = policy ? policy : "";
  setenv("OMP_WAIT_POLICY", "ACTIVE", 1);
  EXPECT_EQ(run_summary(s, res, 1)["openmp_wait_policy"], "ACTIVE");
  unsetenv("OMP_WAIT_POLICY");
  EXPECT_EQ(run_summary(s, res, 1)["openmp_wait_policy"], "unset");
  if (policy) setenv("OMP_WAIT_POLICY", saved.c_str(), 1);
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json.tmp"));
  std::filesystem::remove_all(dir);
}
