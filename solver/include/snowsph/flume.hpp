// The Kato et al. (2012) snow-avalanche flume as used by Abdelrazek, Kimura & Shimizu (2014): an inclined
// plane, a circular fillet (the snow-smoothed joint) and a horizontal run-out, with no side walls, a snow cube
// released above its upper end, and optional obstacles at the bottom of the slope.
//
// Frame: x horizontal downslope (0 at the slope's top edge), y lateral (0 on the centre line, +y to the left
// looking downslope), z up (0 = the run-out floor). The surface profile z(x) does not depend on y.
// The path coordinate s runs along the surface from the top edge, through the fillet, along the run-out.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "snowsph/plan_grid.hpp"
#include "snowsph/vec.hpp"

namespace snowsph {

// The surface profile in the x-z plane: slope line, tangent circular arc, floor line.
class FlumeProfile {
 public:
  FlumeProfile() = default;
  // angle in degrees; lengths in m measured along each panel to the (unfilleted) corner; fillet radius in m.
  FlumeProfile(double slope_angle_deg, double slope_length, double runout_length, double fillet_radius);

  double slope_angle() const { return theta_; }          // rad
  double corner_x() const { return xc_; }                // m, plan x of the panels' joint
  double top_z() const { return ztop_; }                 // m, height of the slope's top edge
  double end_x() const { return xend_; }                 // m, plan x of the run-out's far edge
  double fillet_radius() const { return R_; }
  double length() const { return s_end_; }              // m, total path length
  double foot_s() const { return s_t1_ + 0.5 * R_ * theta_; }  // m, mid-fillet: the slope foot
  double s_fillet_start() const { return s_t1_; }
  double s_fillet_end() const { return s_t2_; }

  // Point on the surface at path coordinate s (extrapolated linearly beyond either end), and its unit normal
  // (pointing up, away from the solid).
  Vec3 point(double s) const;   // (x, 0, z)
  Vec3 normal(double s) const;  // (nx, 0, nz)
  double surface_z(double x) const;  // surface height above plan x (floor level beyond the end)
  double cos_slope(double x) const;  // cosine of the surface inclination at plan x

  // Nearest surface point of (x, z): its path coordinate and the signed distance above the surface.
  struct Projection { double s, height; };
  Projection project(double x, double z) const;

 private:
  double theta_ = 0, Ls_ = 0, Lr_ = 0, R_ = 0;
  double cos_ = 1, sin_ = 0, tan_ = 0;  // of theta_, once: surface_z() runs per particle in the metrics
  double d_ = 0;                   // tangent length R tan(theta/2)
  double xc_ = 0, ztop_ = 0, xend_ = 0;
  double xt1_ = 0, zt1_ = 0, xt2_ = 0;  // fillet tangent points (T2 on the floor, z = 0)
  double s_t1_ = 0, s_t2_ = 0, s_end_ = 0;
};

// Particles that fell off the flume: removed from the simulation (and counted) once they are `depth` below
// the surface level at their plan position. Used by the core, so it holds only what the test needs.
struct LossRule {
  bool enabled = false;
  FlumeProfile profile;
  double depth = 0.3;  // m
  bool lost(const Vec3& p) const { return enabled && p.z < profile.surface_z(p.x) - depth; }
};

enum class ObstacleType { None, Stakes, NotchedWall };
inline const char* to_string(ObstacleType t) {
  return t == ObstacleType::None ? "none" : t == ObstacleType::Stakes ? "stakes" : "notched_wall";
}

// Obstacles stand on the run-out floor, their upslope face `position` m (horizontally) past the corner.
struct Obstacle {
  ObstacleType type = ObstacleType::None;
  double position = 0.15;         // m past corner_x to the upslope face of the first row / the wall
  double lateral_extent = 0.6;    // m, centred on the flume axis
  // Stakes: vertical cylinders in staggered rows.
  double stake_diameter = 0.03;   // m
  double stake_height = 0.15;     // m
  int stake_rows = 3;
  double row_spacing = 0.06;      // m, centre to centre along x
  double clear_spacing = 0.02;    // m, gap between neighbouring stakes of a row
  // Notched wall: a wall across the flow with a rectangular notch cut down from its top, centred.
  double wall_height = 0.15, wall_thickness = 0.05, notch_width = 0.1, notch_depth = 0.1;  // m
};

// A cylinder standing on the floor (for stakes): centre of its base, radius, height.
struct Stake { double x, y, radius, height; };

struct FlumeMetricsSpec {
  double front_percentile = 99;   // front = this percentile of s over snow on the flume
  double stop_speed = 0.05;       // m/s
  double stop_percentile = 95;    // stopped when this percentile of snow speed stays below stop_speed
  double deposit_cell = 0.02;     // m, plan-view grid cell
  double deposit_threshold = 0.01;  // m, thickness counted as deposit
};

struct Flume {
  FlumeProfile profile;
  double slope_angle_deg = 45, slope_length = 3.6, runout_length = 1.8, width = 1.8, fillet_radius = 0.2;  // m
  double loss_depth = 0.3;        // m below the surface (or off the flume): a particle is lost over the edge
  Vec3 release_size{0.3, 0.3, 0.3};  // m: along x, y, z
  double release_height = 0.55;   // m, bottom face above the slope surface below the cube's centre
  double release_upslope_edge = 0.0;  // m, plan x of the cube's upslope face
  bool release_nodes = true;      // particles on lattice nodes (31^3 at dx = 0.01 m, the paper's count)
  double release_jitter = 0;      // each particle off its node by up to this many dx per axis (geometry.hpp)
  std::uint64_t release_seed = 1; // the jitter's seed
  Obstacle obstacle;
  FlumeMetricsSpec metrics;
  Georeference georeference;

  void build_profile() { profile = FlumeProfile(slope_angle_deg, slope_length, runout_length, fillet_radius); }
  // The release cube's box (axis-aligned, bottom face horizontal).
  std::array<Vec3, 2> release_box() const;
  // Obstacle pieces: stakes as cylinders; the notched wall as boxes (min, max).
  std::vector<Stake> stakes() const;
  std::vector<std::array<Vec3, 2>> wall_boxes() const;
  // Plan x of the obstacle's upslope face, or nothing without obstacle.
  std::optional<double> obstacle_x() const;
  // The narrowest gap the obstacle leaves (stake clear spacing, notch width), m; nothing without obstacle.
  std::optional<double> narrowest_gap() const;
  // Closed rings in plan view (x, y): the flume footprint, and one per obstacle piece.
  std::vector<std::array<double, 2>> outline() const;
  std::vector<std::vector<std::array<double, 2>>> obstacle_outlines() const;
  LossRule loss_rule() const { return {true, profile, loss_depth}; }
};

}  // namespace snowsph
