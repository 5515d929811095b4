#include "snowsph/params.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace snowsph {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using T = ParamType;

// Box-type walls are "tank" (fluid inside) and "solid_box" (fluid outside); "rectangle" is a plane piece.
constexpr const char* kBoxes = "tank,solid_box";

const ParamSpec kParams[] = {
  {"/name", T::String, "", nullptr, 0, 0, false, nullptr, nullptr, "Scene name, used in outputs."},
  {"/description", T::String, "", "\"\"", 0, 0, false, nullptr, nullptr, "Free text."},
  {"/dimension", T::Integer, "-", nullptr, 2, 3, false, nullptr, nullptr, "2 (x, y; y up) or 3 (x, y, z; z up)."},
  {"/gravity", T::Vector, "m/s^2", "null", -1000, 1000, false, nullptr, nullptr,
   "Gravity vector; default 9.81 m/s^2 down the last axis. Its opposite is 'up' for hydrostatics."},
  {"/end_time", T::Number, "s", nullptr, 0, 1e4, true, nullptr, nullptr, "Simulated time to reach."},
  {"/output", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Output cadence."},
  {"/output/interval", T::Number, "s", "0.01", 0, 1e4, true, nullptr, nullptr, "Spacing of series.csv rows."},
  {"/output/frame_interval", T::Number, "s", "0.05", 0, 1e4, false, nullptr, nullptr,
   "Spacing of VTK frames; 0 writes none (the last state is always written when frames are on)."},
  {"/output/boundary_every_frame", T::Bool, "", "false", 0, 0, false, nullptr, nullptr,
   "false: the boundary, which does not move, is written once (frames/boundary.vtp with its density and pressure at the first frame, /Boundary in snapshots.h5) and the frames hold the snow only (about 8x smaller at the Kato paper resolution); true: every frame holds the boundary too, with its density and pressure then (wall and obstacle pressures over time)."},
  {"/limits", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Hard caps, so that no run hangs."},
  {"/limits/max_steps", T::Integer, "-", "10000000", 1, 1e9, false, nullptr, nullptr, "Step cap."},
  {"/limits/max_wall_seconds", T::Number, "s", "3600", 0, 1e6, true, nullptr, nullptr, "Wall-clock cap."},
  {"/error_estimate", T::Bool, "", "false", 0, 0, false, nullptr, nullptr,
   "Flume scenes: also run the same snow at about 2 dx and 4 dx (about 7 % more cost in 3-D) and report the run-out's resolution error and its Richardson estimate (summary.json error_estimate)."},
  {"/resolution", T::Object, "", nullptr, 0, 0, false, nullptr, nullptr, "Particle spacing and kernel size."},
  {"/resolution/dx", T::Number, "m", nullptr, 1e-6, 10, false, nullptr, nullptr, "Initial particle spacing dx."},
  {"/resolution/h_factor", T::Number, "-", "1.3", 1.0, 2.5, false, nullptr, nullptr,
   "Smoothing length h = h_factor * dx; the cubic spline reaches 2h."},
  {"/resolution/neighbors", T::String, "", "\"verlet_list\"", 0, 0, false, "verlet_list,cell_scan", nullptr,
   "verlet_list: pairs within 2h plus a 10 % skin stored, rebuilt when a pair may have closed in by the skin (fastest; about 4 B per pair); cell_scan: no stored list, the grid's cells scanned at every evaluation (about half the memory, inviscid material only)."},
  {"/fluid", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Weakly compressible fluid (eq 29-30)."},
  {"/fluid/rho0", T::Number, "kg/m^3", "1000", 1, 1e5, false, nullptr, nullptr, "Reference density rho0."},
  {"/fluid/gamma", T::Number, "-", "7", 1, 10, false, nullptr, nullptr, "Tait exponent."},
  {"/fluid/sound_speed_factor", T::Number, "-", "10", 1, 100, false, nullptr, nullptr,
   "c0 = factor * sqrt(2 g H); 10 keeps density variations near 1%."},
  {"/fluid/reference_depth", T::Number, "m", "0", 0, 1e4, false, nullptr, nullptr,
   "H in c0 = factor * sqrt(2 g H); 0 takes the tallest fluid block's height."},
  {"/fluid/sound_speed", T::Number, "m/s", "0", 0, 1e5, false, nullptr, nullptr,
   "c0 given directly (overrides factor and H); 0 derives it."},
  {"/material", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Rheology."},
  {"/material/model", T::String, "", "\"newtonian\"", 0, 0, false, "newtonian,bingham_mohr_coulomb", nullptr,
   "Material module: newtonian (constant viscosity) or bingham_mohr_coulomb (snow, eq 9-11)."},
  {"/material/viscosity", T::Number, "Pa s", "0", 0, 1e7, false, nullptr, nullptr,
   "newtonian: dynamic viscosity mu (stress tensor form, eq 25-28); 0 skips the viscous pass."},
  {"/material/cohesion", T::Number, "Pa", "0", 0, 1e6, false, nullptr, nullptr,
   "bingham_mohr_coulomb: cohesion c in tau_y = c + max(P,0) tan(phi)."},
  {"/material/tan_phi", T::Number, "-", "0.87", 0, 10, false, nullptr, nullptr,
   "bingham_mohr_coulomb: tan of the internal friction angle (Kato snow: 0.87)."},
  {"/material/plastic_viscosity", T::Number, "Pa s", "1", 0, 1e7, false, nullptr, nullptr,
   "bingham_mohr_coulomb: plastic viscosity mu_B (not given by the paper; an assumption)."},
  {"/material/papanastasiou_m", T::Number, "s", "1000", 1e-3, 1e6, false, nullptr, nullptr,
   "bingham_mohr_coulomb: stress-growth exponent m of the regularisation (paper: 1000 s)."},
  {"/material/viscosity_treatment", T::String, "", "\"explicit\"", 0, 0, false, "explicit,implicit", nullptr,
   "explicit: in the force pass (bingham: mu_eq capped, dt bounded by the viscosity); implicit: backward-Euler CG solve each step, uncapped."},
  {"/material/viscous_operator", T::String, "", "\"morris\"", 0, 0, false, "morris,stress_tensor", nullptr,
   "morris: Morris et al. (1997) eq 30 with no-slip walls (explicit and implicit); stress_tensor: the paper's eq 25 (explicit only)."},
  {"/material/wall_no_slip", T::String, "", "\"ratio_capped\"", 0, 0, false, "ratio_capped,morris1997", nullptr,
   "The walls' no-slip factor beta = 1 + d_b/d_i (viscous terms and velocity gradient): ratio_capped caps d_b/d_i at 1.5 (beta <= 2.5, linear extrapolation; the more accurate on Bingham Poiseuille); morris1997 caps beta at 1.5 as Morris et al. (1997) (the more accurate on Newtonian Poiseuille). docs/validation.md."},
  {"/material/solver_tolerance", T::Number, "-", "1e-4", 1e-12, 0.1, false, nullptr, nullptr,
   "implicit: CG residual relative to the starting one, i.e. the step's viscous impulse dt L v."},
  {"/material/solver_max_iterations", T::Integer, "-", "500", 1, 100000, false, nullptr, nullptr,
   "implicit: a solve needing more iterations stops the run as unstable."},
  {"/material/solver_picard_iterations", T::Integer, "-", "1", 1, 50, false, nullptr, nullptr,
   "implicit bingham: most solves per step; between them mu_eq is re-evaluated from the solved velocities (Picard)."},
  {"/material/solver_picard_tolerance", T::Number, "-", "1e-3", 0, 1, false, nullptr, nullptr,
   "implicit bingham: Picard passes stop once the velocities change by less than this, relative; 0 = always the most."},
  {"/material/solver_initial_guess", T::String, "", "\"extrapolated\"", 0, 0, false, "explicit,last_step,extrapolated", nullptr,
   "implicit: CG starts from the explicit velocities, from them plus the last solve's velocity change, or plus that change extrapolated from the last two steps, 2 dv^n - dv^(n-1) (fewest iterations; one Picard pass only, else last_step); a guess is taken only if its residual is below the explicit start's, and the tolerance still refers to that start's residual."},
  {"/material/solver_preconditioner", T::String, "", "\"jacobi\"", 0, 0, false,
   "jacobi,symmetric_gauss_seidel,incomplete_cholesky", nullptr,
   "implicit: jacobi (parallel), symmetric_gauss_seidel (fewer iterations, serial sweeps) or incomplete_cholesky (fewest; factor kept over solves, serial triangular solves)."},
  {"/material/solver_refactor_interval", T::Integer, "-", "20", 0, 100000, false, nullptr, nullptr,
   "implicit, incomplete_cholesky: most solves on one factor (also rebuilt at renumbering or when iterations double); 0 = no limit."},
  {"/material/viscosity_cap", T::Number, "Pa s", "0", 0, 1e9, false, nullptr, nullptr,
   "bingham_mohr_coulomb, explicit treatment: mu_eq is clamped here; 0 = auto, max(0.125 h rho0 c0 / C, 30 mu_B): no extra steps over the Courant limit, plug creep ~3 %."},
  {"/artificial_viscosity", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Monaghan (eq 31-34)."},
  {"/artificial_viscosity/alpha", T::Number, "-", "0.01", 0, 10, false, nullptr, nullptr, "Linear term alpha."},
  {"/artificial_viscosity/beta", T::Number, "-", "1.0", 0, 10, false, nullptr, nullptr, "Quadratic term beta."},
  {"/artificial_viscosity/epsilon", T::Number, "-", "0.01", 1e-6, 1, false, nullptr, nullptr,
   "Singularity guard epsilon in mu_ij = h v.r/(r^2 + epsilon h^2)."},
  {"/density_diffusion", T::Object, "", "{}", 0, 0, false, nullptr, nullptr,
   "delta-SPH (Molteni & Colagrossi 2009, hydrostatic correction of Fourtakas et al. 2019); not in the paper."},
  {"/density_diffusion/delta", T::Number, "-", "0", 0, 1, false, nullptr, nullptr,
   "Diffusion coefficient delta; 0 turns it off, 0.1 is the usual value."},
  {"/artificial_stress", T::Object, "", "{}", 0, 0, false, nullptr, nullptr,
   "Monaghan (2000) artificial stress against the tensile instability (docs/kato.md: spreading snow clumps); not in the paper."},
  {"/artificial_stress/epsilon", T::Number, "-", "0", 0, 1, false, nullptr, nullptr,
   "epsilon: a particle in tension (p < 0) adds epsilon |p|/rho^2 (W(r)/W(dx))^4 to its pairs' pressure terms (repulsive at close range); 0 turns it off, 0.2 is Monaghan's value."},
  {"/time_stepping", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Predictor-corrector (eq 36-39)."},
  {"/time_stepping/cfl", T::Number, "-", "0.2", 0, 1, true, nullptr, nullptr,
   "C in dt = min(C h/(c0+|v|max), C sqrt(h/|a|max), 0.125 h^2/nu): the viscous bound is not scaled by C."},
  {"/stability", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Bounds that stop a run as unstable."},
  {"/stability/density_ratio_min", T::Number, "-", "0.8", 0.01, 1, false, nullptr, nullptr,
   "Lowest fluid rho/rho0 allowed."},
  {"/stability/density_ratio_max", T::Number, "-", "1.25", 1, 100, false, nullptr, nullptr,
   "Highest fluid rho/rho0 allowed."},
  {"/domain", T::Object, "", "null", 0, 0, false, nullptr, nullptr,
   "Outside this box a particle has escaped. Required, except with a flume (which sets it)."},
  {"/domain/min", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, nullptr, "Lower corner."},
  {"/domain/max", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, nullptr, "Upper corner."},
  {"/domain/periodic", T::BoolVector, "", "null", 0, 0, false, nullptr, nullptr,
   "Per-axis periodic wrap (default none); a periodic axis must span at least 6.6h (3 search radii)."},
  {"/boundary", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Dynamic boundary particles (section 4)."},
  {"/boundary/layers", T::Integer, "-", "2", 1, 8, false, nullptr, nullptr, "Rows of particles per wall."},
  {"/boundary/layer_spacing", T::Number, "dx", "0.5", 0.25, 2, false, nullptr, nullptr,
   "Distance between rows, in dx; rows are staggered by dx/2 along the wall."},
  {"/fluid_blocks", T::Array, "", "[]", 0, 0, false, nullptr, nullptr,
   "Fluid volumes (at least one, unless a flume makes its release block)."},
  {"/fluid_blocks/*/min", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, nullptr, "Lower corner."},
  {"/fluid_blocks/*/max", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, nullptr, "Upper corner."},
  {"/fluid_blocks/*/velocity", T::Vector, "m/s", "null", -1e3, 1e3, false, nullptr, nullptr,
   "Initial velocity (default 0)."},
  {"/fluid_blocks/*/hydrostatic", T::Bool, "", "true", 0, 0, false, nullptr, nullptr,
   "Start at the hydrostatic density below the block's top."},
  {"/walls", T::Array, "", "[]", 0, 0, false, nullptr, nullptr, "Boundaries; none listed, none made."},
  {"/walls/*/type", T::String, "", nullptr, 0, 0, false, "tank,solid_box,rectangle", nullptr,
   "tank: box with walls facing in; solid_box: obstacle, walls facing out; rectangle: plane piece."},
  {"/walls/*/min", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, kBoxes, "Lower corner of the box."},
  {"/walls/*/max", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, kBoxes, "Upper corner of the box."},
  {"/walls/*/open_top", T::Bool, "", "true", 0, 0, false, nullptr, "tank", "No wall on the top face."},
  {"/walls/*/origin", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, "rectangle", "A corner."},
  {"/walls/*/u", T::Vector, "m", nullptr, -1e5, 1e5, false, nullptr, "rectangle", "First edge vector."},
  {"/walls/*/v", T::Vector, "m", "null", -1e5, 1e5, false, nullptr, "rectangle",
   "Second edge vector (3-D only, required there)."},
  {"/walls/*/tile", T::Bool, "", "false", 0, 0, false, nullptr, "rectangle",
   "Sample as one tile of a periodic axis: no particles on the far edge(s), which are the near ones again."},
  {"/walls/*/flip", T::Bool, "", "false", 0, 0, false, nullptr, "rectangle",
   "Fluid on the -n side (n = u x v in 3-D, u turned +90 deg in 2-D)."},
  {"/walls/*/kind", T::String, "", "\"wall\"", 0, 0, false, "wall,obstacle", nullptr,
   "Label kept in outputs: wall or obstacle."},
  {"/boundary/skip_unreached", T::Bool, "", "true", 0, 0, false, nullptr, nullptr,
   "Skip boundary particles no fluid can reach this step (no neighbour work, no density update); results unchanged."},
  {"/flume", T::Object, "", "null", 0, 0, false, nullptr, nullptr,
   "The Kato et al. (2012) avalanche flume, 3-D only (docs/kato.md): slope, fillet, run-out, release cube, obstacle. "
   "It makes the snow block, the walls and the domain, so fluid_blocks, walls and domain are then not given."},
  {"/flume/slope_angle_deg", T::Number, "deg", "45", 0, 89, false, nullptr, nullptr,
   "Slope inclination; 0 is a flat flume, 90 is refused (the surface must be a function of plan x)."},
  {"/flume/slope_length", T::Number, "m", "3.6", 0, 100, true, nullptr, nullptr,
   "Length of the inclined part along the slope, to the (unfilleted) corner: four 0.9 m panels."},
  {"/flume/runout_length", T::Number, "m", "1.8", 0, 100, true, nullptr, nullptr,
   "Length of the horizontal run-out from the corner: two 0.9 m panels."},
  {"/flume/width", T::Number, "m", "1.8", 0, 100, true, nullptr, nullptr, "Flume width; no side walls."},
  {"/flume/fillet_radius", T::Number, "m", "0.2", 0, 10, false, nullptr, nullptr,
   "Radius of the circular fillet that smooths the slope-floor joint (the experiment smoothed it with snow); an assumption."},
  {"/flume/loss_depth", T::Number, "m", "0.3", 0, 100, true, nullptr, nullptr,
   "Snow this far below the flume surface level (it fell off a side or the end) is removed and counted as lost (at the next neighbour-list build, within 25 steps)."},
  {"/flume/release", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "The snow cube released at t = 0."},
  {"/flume/release/size", T::Vector, "m", "[0.3, 0.3, 0.3]", 0, 100, true, nullptr, nullptr,
   "Block size along x (downslope, horizontal), y and z."},
  {"/flume/release/height", T::Number, "m", "0.55", 0, 100, false, nullptr, nullptr,
   "Height of the block's bottom face above the slope surface below the block's centre."},
  {"/flume/release/upslope_edge", T::Number, "m", "0", -100, 100, false, nullptr, nullptr,
   "Plan x of the block's upslope face (0 = above the slope's top edge)."},
  {"/flume/release/lattice", T::String, "", "\"nodes\"", 0, 0, false, "nodes,cells", nullptr,
   "nodes: particles on lattice nodes, faces included (31^3 at dx = 0.01 m, the paper's count); cells: cell-centred (30^3)."},
  {"/flume/release/jitter", T::Number, "dx", "0", 0, 0.25, false, nullptr, nullptr,
   "Each snow particle moved off its lattice site by up to this fraction of dx on every axis (uniform, reproducible from the seed); 0: the lattice. For ensembles that measure how much of a result is the particles' arrangement."},
  {"/flume/release/seed", T::Integer, "-", "1", 0, 2147483647, false, nullptr, nullptr,
   "Seed of the release's jitter (unused without jitter)."},
  {"/flume/obstacle", T::Object, "", "{}", 0, 0, false, nullptr, nullptr,
   "Obstacle on the run-out floor; the paper gives no dimensions, so every one is an assumption."},
  {"/flume/obstacle/type", T::String, "", "\"none\"", 0, 0, false, "none,stakes,notched_wall", nullptr,
   "none (case A), stakes (staggered rows of upright cylinders: cases B, C) or notched_wall (case D)."},
  {"/flume/obstacle/position", T::Number, "m", "0.15", 0, 100, false, nullptr, nullptr,
   "Horizontal distance from the slope corner to the obstacle's upslope face."},
  {"/flume/obstacle/lateral_extent", T::Number, "m", "0.6", 0, 100, true, nullptr, nullptr,
   "Width across the flume covered by the obstacle, centred."},
  {"/flume/obstacle/stake_diameter", T::Number, "m", "0.03", 0, 10, true, nullptr, nullptr, "stakes: diameter."},
  {"/flume/obstacle/stake_height", T::Number, "m", "0.15", 0, 10, true, nullptr, nullptr, "stakes: height."},
  {"/flume/obstacle/stake_rows", T::Integer, "-", "3", 1, 50, false, nullptr, nullptr, "stakes: rows (staggered)."},
  {"/flume/obstacle/row_spacing", T::Number, "m", "0.06", 0, 10, true, nullptr, nullptr,
   "stakes: centre-to-centre distance between rows."},
  {"/flume/obstacle/clear_spacing", T::Number, "m", "0.02", 0, 10, true, nullptr, nullptr,
   "stakes: gap between neighbouring stakes of a row (case B 0.02, case C 0.04)."},
  {"/flume/obstacle/wall_height", T::Number, "m", "0.15", 0, 10, true, nullptr, nullptr, "notched_wall: height."},
  {"/flume/obstacle/wall_thickness", T::Number, "m", "0.05", 0, 10, true, nullptr, nullptr, "notched_wall: thickness."},
  {"/flume/obstacle/notch_width", T::Number, "m", "0.1", 0, 10, true, nullptr, nullptr, "notched_wall: notch width."},
  {"/flume/obstacle/notch_depth", T::Number, "m", "0.1", 0, 10, true, nullptr, nullptr,
   "notched_wall: notch depth from the top (equal to the height: an opening down to the floor)."},
  {"/flume/metrics", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Run-out and deposit metrics."},
  {"/flume/metrics/front_percentile", T::Number, "-", "99", 50, 100, false, nullptr, nullptr,
   "Front = this percentile of the path coordinate s over snow on the flume."},
  {"/flume/metrics/stop_speed", T::Number, "m/s", "0.05", 0, 100, true, nullptr, nullptr, "Stopped below this speed."},
  {"/flume/metrics/stop_percentile", T::Number, "-", "95", 50, 100, false, nullptr, nullptr,
   "Stop time: from when this percentile of snow speed stays below stop_speed."},
  {"/flume/metrics/deposit_cell", T::Number, "m", "0.02", 0.001, 10, false, nullptr, nullptr, "Plan-view grid cell size."},
  {"/flume/metrics/deposit_threshold", T::Number, "m", "0.01", 0, 10, false, nullptr, nullptr,
   "Thickness counted as deposit (area, footprint)."},
  {"/flume/georeference", T::Object, "", "null", 0, 0, false, nullptr, nullptr,
   "Places the local frame on a projected map; the .asc grids and deposit.geojson are then in map coordinates."},
  {"/flume/georeference/easting", T::Number, "m", nullptr, -1e8, 1e8, false, nullptr, nullptr, "Easting of the local origin."},
  {"/flume/georeference/northing", T::Number, "m", nullptr, -1e8, 1e8, false, nullptr, nullptr, "Northing of the local origin."},
  {"/flume/georeference/azimuth_deg", T::Number, "deg", "90", 0, 360, false, nullptr, nullptr,
   "Map bearing of the downslope direction (+x), clockwise from grid north."},
  {"/flume/georeference/epsg", T::Integer, "-", "0", 0, 999999, false, nullptr, nullptr, "EPSG code of the projected CRS (0 = unknown)."},
  {"/metrics", T::Object, "", "{}", 0, 0, false, nullptr, nullptr, "Case metrics in series.csv and summary."},
  {"/metrics/front", T::Object, "", "null", 0, 0, false, nullptr, nullptr, "Surge front position."},
  {"/metrics/front/axis", T::Integer, "-", "0", 0, 2, false, nullptr, nullptr, "Axis of travel (0 = x)."},
  {"/metrics/front/origin", T::Number, "m", "0", -1e5, 1e5, false, nullptr, nullptr,
   "Front = max fluid coordinate + dx/2 - origin."},
  {"/metrics/front/scale", T::Number, "m", "1", 0, 1e5, true, nullptr, nullptr, "Z = front / scale."},
  {"/metrics/column_height", T::Object, "", "null", 0, 0, false, nullptr, nullptr, "Residual column height."},
  {"/metrics/column_height/axis", T::Integer, "-", "0", 0, 2, false, nullptr, nullptr, "Horizontal axis."},
  {"/metrics/column_height/at", T::Number, "m", "0", -1e5, 1e5, false, nullptr, nullptr, "Band start."},
  {"/metrics/column_height/band", T::Number, "m", nullptr, 0, 1e5, true, nullptr, nullptr, "Band width."},
  {"/metrics/column_height/base", T::Number, "m", "0", -1e5, 1e5, false, nullptr, nullptr, "Floor level."},
  {"/metrics/column_height/scale", T::Number, "m", "1", 0, 1e5, true, nullptr, nullptr, "H = height / scale."},
};

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::span<const ParamSpec> scene_params() { return kParams; }

const ParamSpec* find_param(const std::string& pattern) {
  for (const auto& p : kParams)
    if (pattern == p.pointer) return &p;
  return nullptr;
}

const char* to_string(ParamType t) {
  switch (t) {
    case T::Number: return "number";
    case T::Integer: return "integer";
    case T::Bool: return "boolean";
    case T::String: return "string";
    case T::Vector: return "number[dim]";
    case T::BoolVector: return "boolean[dim]";
    case T::Array: return "array";
    case T::Object: return "object";
  }
  return "?";
}

std::string range_text(const ParamSpec& p) {
  if (p.choices) {
    std::string c = p.choices;
    for (std::size_t k = 0; (k = c.find(',', k)) != std::string::npos; k += 2) c.replace(k, 1, ", ");
    return std::string("one of: ").append(c);
  }
  if (p.type == T::Number || p.type == T::Integer || p.type == T::Vector)
  {
    // Built by append: GCC 12 at -O3 gives a false -Wrestrict for chained operator+ on strings.
    std::string r(p.min_exclusive ? "(" : "[");
    return r.append(num(p.min)).append(", ").append(num(p.max)).append("]");
  }
  return "";
}

std::string params_markdown() {
  std::ostringstream s;
  s << "| key (JSON pointer) | type | unit | default | range | description |\n"
    << "|---|---|---|---|---|---|\n";
  for (const auto& p : kParams) {
    std::string def = p.default_json ? p.default_json : "required";
    if (def == "null") def = "see description";
    std::string desc = p.description;
    if (p.applies_to) desc.append(" (walls of type: ").append(p.applies_to).append(")");
    s << "| `" << p.pointer << "` | " << to_string(p.type) << " | " << p.unit << " | " << def << " | "
      << range_text(p) << " | " << desc << " |\n";
  }
  return s.str();
}

}  // namespace snowsph
