// The /flume section of a scene (issue 4): the Kato flume's profile, obstacles, release and metrics, read into
// a typed Flume, plus the snow block, the walls and the domain it implies (docs/kato.md).
#include <cmath>

#include "scene_reader.hpp"

namespace snowsph::scene_detail {

// The flume section: typed Flume, plus the snow block, the walls and the domain it implies.
void read_flume(Reader& r, Scene& s, std::vector<std::string>& warnings) {
  SolverConfig& c = s.solver;
  const std::string b = "/flume";
  if (c.dim != 3) r.fail(b, r.at(b), "the flume is 3-D only (dimension must be 3)");
  for (const char* k : {"/fluid_blocks", "/walls", "/domain"}) {
    const json* v = r.at(k);
    if (v && !(v->is_array() && v->empty()))  // [] is the normalised default
      r.fail(k, v, "not used with a flume (the flume makes the snow block, walls and domain)");
  }
  Flume f;
  f.slope_angle_deg = r.number(b + "/slope_angle_deg", 45);
  f.slope_length = r.number(b + "/slope_length", 3.6);
  f.runout_length = r.number(b + "/runout_length", 1.8);
  f.width = r.number(b + "/width", 1.8);
  f.fillet_radius = r.number(b + "/fillet_radius", 0.2);
  f.loss_depth = r.number(b + "/loss_depth", 0.3);
  r.get(b + "/release"); r.get(b + "/obstacle"); r.get(b + "/metrics");
  f.release_size = r.vec(b + "/release/size", Vec3{0.3, 0.3, 0.3});
  f.release_height = r.number(b + "/release/height", 0.55);
  f.release_upslope_edge = r.number(b + "/release/upslope_edge", 0);
  f.release_nodes = r.get(b + "/release/lattice") != "cells";
  f.release_jitter = r.number(b + "/release/jitter", 0);
  f.release_seed = static_cast<std::uint64_t>(r.number(b + "/release/seed", 1));
  Obstacle& o = f.obstacle;
  const json type = r.get(b + "/obstacle/type");
  o.type = type == "stakes" ? ObstacleType::Stakes : type == "notched_wall" ? ObstacleType::NotchedWall : ObstacleType::None;
  if (o.type == ObstacleType::Stakes) {
    o.stake_diameter = r.number(b + "/obstacle/stake_diameter", 0.03);
    o.stake_height = r.number(b + "/obstacle/stake_height", 0.15);
    o.stake_rows = static_cast<int>(r.number(b + "/obstacle/stake_rows", 3));
    o.row_spacing = r.number(b + "/obstacle/row_spacing", 0.06);
    o.clear_spacing = r.number(b + "/obstacle/clear_spacing", 0.02);
  }
  if (o.type == ObstacleType::NotchedWall) {
    o.wall_height = r.number(b + "/obstacle/wall_height", 0.15);
    o.wall_thickness = r.number(b + "/obstacle/wall_thickness", 0.05);
    o.notch_width = r.number(b + "/obstacle/notch_width", 0.1);
    o.notch_depth = r.number(b + "/obstacle/notch_depth", 0.1);
  }
  if (o.type != ObstacleType::None) {
    o.position = r.number(b + "/obstacle/position", 0.15);
    o.lateral_extent = r.number(b + "/obstacle/lateral_extent", 0.6);
  }
  // Each obstacle type's keys belong to it alone.
  const std::string ob = b + "/obstacle";
  if (o.type != ObstacleType::Stakes)
    r.unused(ob, {"stake_diameter", "stake_height", "stake_rows", "row_spacing", "clear_spacing"}, "only used by obstacle type stakes");
  if (o.type != ObstacleType::NotchedWall)
    r.unused(ob, {"wall_height", "wall_thickness", "notch_width", "notch_depth"}, "only used by obstacle type notched_wall");
  if (o.type == ObstacleType::None) r.unused(ob, {"position", "lateral_extent"}, "not used without an obstacle (type none)");
  auto& m = f.metrics;
  m.front_percentile = r.number(b + "/metrics/front_percentile", 99);
  m.stop_speed = r.number(b + "/metrics/stop_speed", 0.05);
  m.stop_percentile = r.number(b + "/metrics/stop_percentile", 95);
  m.deposit_cell = r.number(b + "/metrics/deposit_cell", 0.02);
  m.deposit_threshold = r.number(b + "/metrics/deposit_threshold", 0.01);
  if (r.present(b + "/georeference") && r.get(b + "/georeference").is_object()) {
    auto& g = f.georeference;
    g.enabled = true;
    g.easting_m = r.number(b + "/georeference/easting");
    g.northing_m = r.number(b + "/georeference/northing");
    g.azimuth_deg = r.number(b + "/georeference/azimuth_deg", 90);
    g.epsg = static_cast<int>(r.number(b + "/georeference/epsg", 0));
  }
  if (!r.errors.empty()) return;

  // Consistency of the lengths, now that each is valid.
  const double d = f.fillet_radius * std::tan(0.5 * f.slope_angle_deg * M_PI / 180.0);
  if (d > f.slope_length || d > f.runout_length)
    return r.fail(b + "/fillet_radius", r.at(b + "/fillet_radius"),
                  "fillet too large: its tangent length " + std::to_string(d) + " m exceeds a panel length");
  f.build_profile();
  // The plan-view grids (deposit, peaks) are held in memory: bound them as the output rows are bounded.
  const double cells = std::ceil(f.profile.end_x() / m.deposit_cell) * std::ceil(f.width / m.deposit_cell);
  if (cells > 1e7)
    return r.fail(b + "/metrics/deposit_cell", r.at(b + "/metrics/deposit_cell"),
                  "the plan-view grid would have " + std::to_string(static_cast<long long>(cells)) +
                      " cells, more than 1e7: use a larger cell");
  const double x_obst = f.profile.corner_x() + o.position;
  if (o.type != ObstacleType::None) {
    if (o.position < d + (o.type == ObstacleType::Stakes ? 0.0 : 0.0))
      r.fail(b + "/obstacle/position", r.at(b + "/obstacle/position"),
             "obstacle must stand on the flat run-out: position >= fillet tangent length " + std::to_string(d) + " m");
    const double depth = o.type == ObstacleType::Stakes ? 2 * 0.5 * o.stake_diameter + (o.stake_rows - 1) * o.row_spacing
                                                        : o.wall_thickness;
    if (x_obst + depth > f.profile.end_x())
      r.fail(b + "/obstacle/position", r.at(b + "/obstacle/position"), "obstacle reaches beyond the run-out's end");
    if (o.lateral_extent > f.width)
      r.fail(b + "/obstacle/lateral_extent", r.at(b + "/obstacle/lateral_extent"), "wider than the flume");
    if (o.type == ObstacleType::NotchedWall && o.notch_width >= o.lateral_extent)
      r.fail(b + "/obstacle/notch_width", r.at(b + "/obstacle/notch_width"), "must be narrower than lateral_extent");
    if (o.type == ObstacleType::NotchedWall && o.notch_depth > o.wall_height)
      r.fail(b + "/obstacle/notch_depth", r.at(b + "/obstacle/notch_depth"), "must not exceed wall_height");
    const auto gap = f.narrowest_gap();
    if (gap && *gap < 2 * c.h())
      warnings.push_back("obstacle not resolved: its narrowest gap " + std::to_string(*gap) + " m is below the support radius 2h = " +
                         std::to_string(2 * c.h()) + " m at dx = " + std::to_string(c.dx) + " m");
  }
  if (f.release_size.y > f.width)
    r.fail(b + "/release/size/1", r.at(b + "/release/size"), "release block wider than the flume");
  // As for fluid blocks (scene_json.cpp): a release thinner than dx/2 on an axis is below the resolution. It
  // was made as one layer of nodes, each of mass rho0 dx^3: a 1 mm slab at dx = 0.02 m carried 23 times its snow.
  for (int a = 0; a < 3; ++a)
    if (f.release_size[a] < 0.5 * c.dx * (1 - 1e-9)) {  // (dx/2 itself passes: 0.01 / 0.02 rounds below 0.5)
      r.fail(b + "/release/size/" + std::to_string(a), r.at(b + "/release/size"),
             "release block below the resolution: it is " + std::to_string(f.release_size[a]) + " m along axis " +
                 std::to_string(a) + ", less than dx/2 = " + std::to_string(0.5 * c.dx) +
                 " m (its particles, of mass rho0 dx^3 each, would carry more snow than it holds)");
      break;
    }
  // The release height is measured from the surface below the block's centre, so the centre must lie over
  // the flume; a block beyond either end would fall beside it (100 m upslope, it began 100 m up in the air and
  // its run failed on a neighbour grid too large; session 29).
  const double centre = f.release_upslope_edge + 0.5 * f.release_size.x;
  if (centre < 0 || centre > f.profile.end_x())
    r.fail(b + "/release/upslope_edge", r.at(b + "/release/upslope_edge"),
           "the release block's centre (plan x = " + std::to_string(centre) +
               " m) must lie over the flume, from its top edge (x = 0) to its end (x = " +
               std::to_string(f.profile.end_x()) + " m): upslope_edge from " + std::to_string(-0.5 * f.release_size.x) +
               " to " + std::to_string(f.profile.end_x() - 0.5 * f.release_size.x) + " m with this size");

  // The release block must not start inside the flume or an obstacle: snow particles below the surface sit
  // behind the wall rows, and deeper than 2h they feel no wall at all and fall through it (docs/stability.md).
  // The block's bottom face is horizontal and the surface only falls downslope, so over the part of the block
  // that lies above the flume the surface is highest at its upslope end.
  // A jittered release's particles may lie up to jitter dx outside the box: the checks take the box that much
  // larger (`reach`; the lattice's box itself without jitter).
  const auto box = f.release_box();
  const double j = f.release_jitter * s.solver.dx;
  const std::array<Vec3, 2> reach{box[0] - Vec3{j, j, j}, box[1] + Vec3{j, j, j}};
  const double xa = std::max(reach[0].x, 0.0), xb = std::min(reach[1].x, f.profile.end_x());
  if (xa < xb && reach[0].z < f.profile.surface_z(xa) - 1e-9) {
    const double need = f.release_height + f.profile.surface_z(xa) - reach[0].z;
    r.fail(b + "/release/height", r.at(b + "/release/height"),
           "release block intersects the slope: its bottom face (z = " + std::to_string(reach[0].z) + " m" +
               (j > 0 ? ", less the jitter" : "") + ") lies " +
               std::to_string(f.profile.surface_z(xa) - reach[0].z) + " m below the surface at x = " +
               std::to_string(xa) + " m; with this slope, size and upslope_edge the height must be at least " +
               std::to_string(need) + " m");
  }
  auto overlaps_block = [&](double x0, double x1, double y0, double y1, double top) {
    return x0 < reach[1].x && reach[0].x < x1 && y0 < reach[1].y && reach[0].y < y1 && reach[0].z < top;
  };
  for (const auto& st : f.stakes())
    if (overlaps_block(st.x - st.radius, st.x + st.radius, st.y - st.radius, st.y + st.radius, st.height)) {
      r.fail(b + "/release/upslope_edge", r.at(b + "/release/upslope_edge"),
             "release block intersects a stake of the obstacle (at x = " + std::to_string(st.x) + " m)");
      break;
    }
  for (const auto& wb : f.wall_boxes())
    if (overlaps_block(wb[0].x, wb[1].x, wb[0].y, wb[1].y, wb[1].z)) {
      r.fail(b + "/release/upslope_edge", r.at(b + "/release/upslope_edge"),
             "release block intersects the obstacle wall (x = " + std::to_string(wb[0].x) + " to " +
                 std::to_string(wb[1].x) + " m)");
      break;
    }
  if (!r.errors.empty()) return;

  // Snow block, walls, domain.
  FluidBlock blk;
  blk.box = {box[0], box[1]};
  blk.hydrostatic = false;  // released in free fall: no pressure yet
  blk.nodes = f.release_nodes;
  blk.jitter = f.release_jitter;
  blk.seed = f.release_seed;
  s.geometry.blocks.push_back(blk);
  Wall surface;
  surface.type = WallType::Profile;
  surface.profile = f.profile;
  surface.width = f.width;
  s.geometry.walls.push_back(surface);
  for (const auto& st : f.stakes()) {
    Wall w;
    w.type = WallType::Cylinder;
    w.base = {st.x, st.y, 0};
    w.radius = st.radius;
    w.height = st.height;
    w.kind = Kind::Obstacle;
    s.geometry.walls.push_back(w);
  }
  for (const auto& wb : f.wall_boxes()) {
    Wall w;
    w.type = WallType::SolidBox;
    w.box = {wb[0], wb[1]};
    w.kind = Kind::Obstacle;
    s.geometry.walls.push_back(w);
  }
  // Room for snow leaving the flume until it is removed (loss_depth below the surface): ballistic paths off
  // the far end travel about 1 m before that.
  const double top = std::max(f.profile.top_z(), box[1].z);
  c.domain = {Vec3{std::min(0.0, box[0].x) - 0.5, -0.5 * f.width - 0.6, -f.loss_depth - 0.5},
              Vec3{f.profile.end_x() + 1.5, 0.5 * f.width + 0.6, top + 0.5}};
  c.loss = f.loss_rule();
  s.flume = f;
}

}  // namespace snowsph::scene_detail
