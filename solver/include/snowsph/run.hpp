// The run driver shared by the command line and the service's workers: builds the particles, steps the
// simulation to the end time (or a stop), writes series.csv, the VTK frames and snapshots.h5, and for flume
// scenes front.csv, deposit.asc, peak_velocity.asc and deposit.geojson (docs/output-format.md); returns the
// figures of the summary (summary_json.hpp turns them into summary.json, which the caller writes).
#pragma once
#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "snowsph/avalanche.hpp"
#include "snowsph/metrics.hpp"
#include "snowsph/scene.hpp"
#include "snowsph/simulation.hpp"
#include "snowsph/stability_monitor.hpp"

namespace snowsph {

enum class RunStatus { Completed, Unstable, Cancelled, LimitReached };
inline const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::Completed: return "completed";
    case RunStatus::Unstable: return "unstable";
    case RunStatus::Cancelled: return "cancelled";
    case RunStatus::LimitReached: return "limit_reached";
  }
  return "?";
}

struct Progress {
  double time = 0, end_time = 0;  // s
  std::int64_t steps = 0;
  double wall_seconds = 0;
  double particle_steps_per_second = 0;
  double eta_seconds = 0;        // estimated wall time left
};

struct RunOptions {
  std::filesystem::path out_dir;  // empty: write nothing
  int threads = 1;
  bool write_frames = true;
  std::function<void(const Progress&)> on_progress;  // called about every progress_interval wall seconds
  double progress_interval = 0.5;                    // s
  const std::atomic<bool>* cancel = nullptr;         // checked every step
  std::string scene_json;  // the (normalised) scene text, kept in snapshots.h5 for provenance
  bool write_snapshots = true;  // snapshots.h5 beside the VTK frames
};

struct RunResult {
  RunStatus status = RunStatus::Completed;
  std::optional<Diagnostic> diagnostic;
  std::string limit_message;     // which cap stopped a LimitReached run
  std::size_t fluid_particles = 0, boundary_particles = 0;
  std::int64_t steps = 0;
  double sim_time = 0;           // s
  double wall_seconds = 0;       // s
  double particle_steps_per_second = 0;  // all particles x steps / wall time
  double mean_neighbors = 0;     // per fluid particle
  std::int64_t neighbor_list_builds = 0;  // Verlet-list builds over the run (0 with cell_scan)
  DtStats dt;
  double initial_mass = 0, final_mass = 0;  // kg, fluid
  NamedValues final_metrics;     // the case metrics at the end
  std::int64_t viscosity_cap_hits = 0, viscosity_evaluations = 0;  // explicit-cap statistics
  Simulation::SolveStats viscous;  // implicit-viscosity statistics
  std::vector<NamedValues> series;  // the series.csv rows
  std::vector<std::string> frames;  // written VTK files, relative to out_dir
  std::string boundary_frame;        // the boundary's VTK file, written once (empty: none, or in every frame)
  std::optional<AvalancheResult> avalanche;  // flume scenes
  std::size_t lost_particles = 0;   // removed by the loss rule
  double lost_mass = 0;             // kg
  std::vector<StabilityWarning> warnings;  // raised by the stability monitor (stability_monitor.hpp)
  StabilityStats stability;                // its extremes over the output samples
};

RunResult run_scene(const Scene& scene, const RunOptions& opt);

// Writes rows as CSV (header from the first row's names).
void write_series_csv(const std::filesystem::path& file, const std::vector<NamedValues>& rows);

}  // namespace snowsph
