// A scene as the solver receives it: typed and validated (see scene_json.hpp for the file format).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "snowsph/config.hpp"
#include "snowsph/geometry.hpp"

namespace snowsph {

struct RunControl {
  double end_time = 1.0;              // simulated time to reach, s
  double output_interval = 0.01;      // series.csv row spacing, s
  double frame_interval = 0.05;       // VTK frame spacing, s; 0 writes no frames
  bool boundary_every_frame = false;  // frames (VTK, HDF5) hold the boundary too; false: it is written once
  std::int64_t max_steps = 10'000'000;  // hard cap: a run never hangs
  double max_wall_seconds = 3600;     // hard cap on wall-clock time, s
  bool error_estimate = false;        // also run at 2 dx and 4 dx (error_estimate.hpp); flume scenes only
};

// Case metrics written with every series row and in the summary.
struct FrontMetric {
  bool enabled = false;
  int axis = 0;          // 0 = x, 1 = y, 2 = z
  double origin = 0;     // m; front = max over fluid of (x_axis - origin) + dx/2 (the particle's half-cell)
  double scale = 1;      // length for the dimensionless front Z = front / scale (e.g. the column width a), m
};
struct ColumnHeightMetric {
  bool enabled = false;
  int axis = 0;          // horizontal axis along which the band is measured
  double at = 0;         // band start (a wall), m
  double band = 0;       // band width, m; fluid with at <= x_axis <= at + band counts
  double base = 0;       // floor level on the up axis, m; height = max up-coordinate + dx/2 - base
  double scale = 1;      // height for the dimensionless H = height / scale, m
};
struct CaseMetrics {
  FrontMetric front;
  ColumnHeightMetric column_height;
};

struct Scene {
  std::string name;
  std::string description;
  SolverConfig solver;
  Geometry geometry;
  RunControl run;
  CaseMetrics metrics;
  std::optional<Flume> flume;  // the avalanche flume (its particles are already in geometry; kept for metrics)
};

}  // namespace snowsph
