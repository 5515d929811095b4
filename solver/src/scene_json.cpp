#include "snowsph/scene_json.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "snowsph/params.hpp"
#include "scene_reader.hpp"

namespace snowsph {
namespace {

using namespace scene_detail;

// Degenerate fluid blocks, rejected before any particle is made (docs/stability.md): a block too small to get
// a particle, blocks that overlap (their particles would coincide: at one point SPH has no pressure gradient,
// and every pair of them is a neighbour pair), and blocks that start inside a solid box or across a tank wall.
void check_blocks(Reader& r, const Scene& s) {
  const SolverConfig& c = s.solver;
  const int dim = c.dim;
  const auto& blocks = s.geometry.blocks;
  auto name = [](std::size_t i) { return "/fluid_blocks/" + std::to_string(i); };
  auto overlap = [dim](const Box& a, const Box& b, double tol) {
    for (int k = 0; k < dim; ++k)
      if (!(a.min[k] < b.max[k] - tol && b.min[k] < a.max[k] - tol)) return false;
    return true;
  };
  const double tol = 1e-9 * c.dx;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const Box& B = blocks[i].box;
    bool valid = true;
    for (int a = 0; a < dim; ++a) valid = valid && B.max[a] > B.min[a];
    if (!valid) continue;  // already reported by check_box
    for (int a = 0; a < dim; ++a)
      if (std::lround((B.max[a] - B.min[a]) / c.dx) < 1) {
        r.fail(name(i) + "/max/" + std::to_string(a), r.at(name(i) + "/max/" + std::to_string(a)),
               "block makes no particles: it is " + std::to_string(B.max[a] - B.min[a]) + " m along axis " +
                   std::to_string(a) + ", less than dx/2 = " + std::to_string(0.5 * c.dx) + " m");
        break;
      }
    for (std::size_t j = 0; j < i; ++j)
      if (overlap(B, blocks[j].box, tol))
        r.fail(name(i), nullptr, "overlaps " + name(j) + ": the two blocks' particles would coincide or sit closer than dx");
    for (std::size_t w = 0; w < s.geometry.walls.size(); ++w) {
      const Wall& W = s.geometry.walls[w];
      const std::string wn = "/walls/" + std::to_string(w);
      if (W.type == WallType::SolidBox && overlap(B, W.box, tol))
        r.fail(name(i), nullptr, "starts inside the solid box " + wn);
      if (W.type == WallType::Tank && overlap(B, W.box, tol)) {
        // Inside on every side that has a wall (an open top lets the block stand above it).
        bool inside = true;
        for (int a = 0; a < dim; ++a) {
          inside = inside && B.min[a] >= W.box.min[a] - tol;
          if (!(a == dim - 1 && W.open_top)) inside = inside && B.max[a] <= W.box.max[a] + tol;
        }
        if (!inside) r.fail(name(i), nullptr, "crosses a wall of the tank " + wn + " (particles would start in the wall)");
      }
    }
  }
}

}  // namespace

SceneLoad parse_scene(const json& doc) {
  SceneLoad out;
  if (!doc.is_object()) {
    out.violations.push_back({"", doc.dump().substr(0, 80), "a scene must be a JSON object"});
    return out;
  }
  // The dimension decides the length of every vector, so read it first.
  int dim = 3;
  if (doc.contains("dimension") && doc["dimension"].is_number_integer()) {
    const auto d = doc["dimension"].get<long long>();
    if (d == 2 || d == 3) dim = static_cast<int>(d);
  }
  Reader r(doc, dim);
  r.unknown_keys(doc, "");
  Scene s;
  s.name = r.text("/name");
  s.description = r.text("/description");
  SolverConfig& c = s.solver;
  c.dim = static_cast<int>(r.number("/dimension", 3));
  const json g = r.get("/gravity");
  if (g.is_array()) c.gravity = r.vec("/gravity");
  else { c.gravity = Vec3{}; c.gravity[dim - 1] = -9.81; r.norm["gravity"] = dim == 2 ? json{0.0, -9.81} : json{0.0, 0.0, -9.81}; }
  s.run.end_time = r.number("/end_time", 1);
  r.get("/output"); r.get("/limits"); r.get("/resolution"); r.get("/fluid"); r.get("/material");
  r.get("/artificial_viscosity"); r.get("/time_stepping"); r.get("/stability"); r.get("/boundary"); r.get("/metrics");
  s.run.output_interval = r.number("/output/interval", 0.01);
  s.run.frame_interval = r.number("/output/frame_interval", 0.05);
  s.run.boundary_every_frame = r.flag("/output/boundary_every_frame", s.run.boundary_every_frame);
  s.run.max_steps = static_cast<std::int64_t>(r.number("/limits/max_steps", 1e7));
  s.run.max_wall_seconds = r.number("/limits/max_wall_seconds", 3600);
  s.run.error_estimate = r.flag("/error_estimate", s.run.error_estimate);
  c.dx = r.number("/resolution/dx", 0.01);
  c.h_factor = r.number("/resolution/h_factor", 1.3);
  c.neighbors = r.get("/resolution/neighbors") == "cell_scan" ? NeighborStorage::CellScan : NeighborStorage::VerletList;
  c.rho0 = r.number("/fluid/rho0", 1000);
  c.gamma = r.number("/fluid/gamma", 7);
  c.sound_speed_factor = r.number("/fluid/sound_speed_factor", 10);
  c.reference_depth = r.number("/fluid/reference_depth", 0);
  c.sound_speed = r.number("/fluid/sound_speed", 0);
  const json model = r.get("/material/model");
  c.material.model = model == "bingham_mohr_coulomb" ? MaterialModel::BinghamMohrCoulomb : MaterialModel::Newtonian;
  c.material.treatment = r.get("/material/viscosity_treatment") == "implicit" ? ViscosityTreatment::Implicit
                                                                              : ViscosityTreatment::Explicit;
  const bool implicit = c.material.treatment == ViscosityTreatment::Implicit;
  // Only the chosen model's and treatment's keys are read (and so filled in the normalised scene, which must
  // stay valid); a key of another is reported below rather than silently unused.
  if (c.material.model == MaterialModel::Newtonian) {
    c.material.viscosity = r.number("/material/viscosity", 0);
  } else {
    c.material.bingham = {r.number("/material/cohesion", 0), r.number("/material/tan_phi", 0.87),
                          r.number("/material/plastic_viscosity", 1), r.number("/material/papanastasiou_m", 1000)};
    if (!implicit) c.material.viscosity_cap = r.number("/material/viscosity_cap", 0);
  }
  c.material.viscous_operator = r.get("/material/viscous_operator") == "stress_tensor" ? ViscousOperator::StressTensor
                                                                                      : ViscousOperator::Morris;
  c.material.wall_no_slip = r.get("/material/wall_no_slip") == "morris1997" ? WallNoSlip::Morris1997 : WallNoSlip::RatioCapped;
  if (c.material.viscous_operator == ViscousOperator::StressTensor && c.material.treatment == ViscosityTreatment::Implicit)
    r.fail("/material/viscous_operator", r.at("/material/viscous_operator"),
           "stress_tensor is explicit only; the implicit treatment solves with the morris operator");
  if (implicit) {
    c.material.solver_tolerance = r.number("/material/solver_tolerance", 1e-4);
    c.material.solver_picard_iterations = static_cast<int>(r.number("/material/solver_picard_iterations", 1));
    c.material.solver_picard_tolerance = r.number("/material/solver_picard_tolerance", 1e-3);
    const json pc = r.get("/material/solver_preconditioner");
    c.material.solver_preconditioner = pc == "symmetric_gauss_seidel" ? Preconditioner::SymmetricGaussSeidel
                                       : pc == "incomplete_cholesky"  ? Preconditioner::IncompleteCholesky
                                                                      : Preconditioner::Jacobi;
    const json guess = r.get("/material/solver_initial_guess");
    c.material.solver_initial_guess = guess == "explicit"    ? InitialGuess::Explicit
                                      : guess == "last_step" ? InitialGuess::LastStep
                                                             : InitialGuess::Extrapolated;
    c.material.solver_refactor_interval = static_cast<int>(r.number("/material/solver_refactor_interval", 20));
    c.material.solver_max_iterations = static_cast<int>(r.number("/material/solver_max_iterations", 500));
  } else {
    r.unused("/material", {"solver_tolerance", "solver_max_iterations", "solver_picard_iterations", "solver_picard_tolerance",
                           "solver_initial_guess", "solver_preconditioner", "solver_refactor_interval"},
             "only used by viscosity_treatment implicit");
  }
  if (implicit)
    r.unused("/material", {"viscosity_cap"}, "only used by viscosity_treatment explicit (the implicit solve takes mu_eq uncapped)");
  // Each model's keys belong to it alone.
  const bool is_bingham = c.material.model == MaterialModel::BinghamMohrCoulomb;
  if (!is_bingham)
    r.unused("/material", {"cohesion", "tan_phi", "plastic_viscosity", "papanastasiou_m", "viscosity_cap"},
             "only used by model bingham_mohr_coulomb");
  else
    r.unused("/material", {"viscosity"}, "only used by model newtonian (use plastic_viscosity)");
  c.art_visc = {r.number("/artificial_viscosity/alpha", 0.01), r.number("/artificial_viscosity/beta", 1.0),
                r.number("/artificial_viscosity/epsilon", 0.01)};
  r.get("/density_diffusion");
  c.density_diffusion.delta = r.number("/density_diffusion/delta", 0);
  r.get("/artificial_stress");
  c.artificial_stress = r.number("/artificial_stress/epsilon", 0);
  c.cfl = r.number("/time_stepping/cfl", 0.2);
  c.density_ratio_min = r.number("/stability/density_ratio_min", 0.8);
  c.density_ratio_max = r.number("/stability/density_ratio_max", 1.25);
  const bool has_flume = r.present("/flume") && r.get("/flume").is_object();
  if (s.run.error_estimate && !has_flume)
    r.fail("/error_estimate", r.at("/error_estimate"), "needs a flume scene (it estimates the run-out's resolution error)");
  if (!has_flume) {
    if (!r.present("/domain")) r.fail("/domain", nullptr, "required object is missing (unless a flume is given)");
    else {
      r.get("/domain");
      c.domain = read_box(r, "/domain");
      check_box(r, "/domain", c.domain, dim);
    }
  }
  const json per = r.get("/domain/periodic");
  if (per.is_array())
    for (int a = 0; a < dim; ++a) c.periodic[a] = per[a].get<bool>();
  s.geometry.boundary_layers = static_cast<int>(r.number("/boundary/layers", 2));
  s.geometry.boundary_layer_spacing = r.number("/boundary/layer_spacing", 0.5);
  c.skip_unreached_boundary = r.flag("/boundary/skip_unreached");

  const json blocks = r.get("/fluid_blocks");
  if (!has_flume && blocks.is_array() && blocks.empty())
    r.fail("/fluid_blocks", r.at("/fluid_blocks"), "needs at least one block (or a flume)");
  double tallest = 0;
  for (std::size_t i = 0; blocks.is_array() && i < blocks.size(); ++i) {
    const std::string base = "/fluid_blocks/" + std::to_string(i);
    FluidBlock b;
    b.box = read_box(r, base);
    check_box(r, base, b.box, dim);
    b.velocity = r.vec(base + "/velocity");
    b.hydrostatic = r.flag(base + "/hydrostatic");
    tallest = std::max(tallest, b.box.max[dim - 1] - b.box.min[dim - 1]);
    s.geometry.blocks.push_back(b);
  }
  std::vector<std::string> warnings;
  if (has_flume) {
    read_flume(r, s, warnings);
    for (const auto& blk : s.geometry.blocks) tallest = std::max(tallest, blk.box.max[dim - 1] - blk.box.min[dim - 1]);
  }
  if (c.reference_depth == 0) c.reference_depth = tallest;

  const json walls = r.get("/walls");
  for (std::size_t i = 0; walls.is_array() && i < walls.size(); ++i) {
    const std::string base = "/walls/" + std::to_string(i);
    if (!walls[i].is_object()) continue;
    const json type = r.get(base + "/type");
    if (!type.is_string()) continue;
    const std::string t = type.get<std::string>();
    Wall w;
    w.kind = r.text(base + "/kind") == "obstacle" ? Kind::Obstacle : Kind::Wall;
    if (t == "rectangle") {
      w.type = WallType::Rectangle;
      w.origin = r.vec(base + "/origin");
      w.u = r.vec(base + "/u");
      w.flip = r.flag(base + "/flip");
      w.tile = r.flag(base + "/tile");
      if (dim == 3) {
        if (!r.present(base + "/v")) r.fail(base + "/v", nullptr, "required in 3-D (second edge of the rectangle)");
        else w.v = r.vec(base + "/v");
      } else if (r.present(base + "/v")) {
        r.fail(base + "/v", r.at(base + "/v"), "not used in 2-D (a rectangle is a segment along u)");
      }
      const double area = dim == 3 ? norm(cross(w.u, w.v)) : norm(w.u);
      if (!(area > 0)) r.fail(base + "/u", r.at(base + "/u"), "edges must be non-zero and not parallel");
    } else {
      w.type = t == "tank" ? WallType::Tank : WallType::SolidBox;
      w.box = read_box(r, base);
      check_box(r, base, w.box, dim);
      if (t == "tank") w.open_top = r.flag(base + "/open_top");
    }
    s.geometry.walls.push_back(w);
  }

  if (!has_flume) check_blocks(r, s);

  if (r.present("/metrics/front") && r.get("/metrics/front").is_object()) {
    auto& f = s.metrics.front;
    f.enabled = true;
    f.axis = static_cast<int>(r.number("/metrics/front/axis"));
    f.origin = r.number("/metrics/front/origin");
    f.scale = r.number("/metrics/front/scale", 1);
  }
  if (r.present("/metrics/column_height") && r.get("/metrics/column_height").is_object()) {
    auto& h = s.metrics.column_height;
    h.enabled = true;
    h.axis = static_cast<int>(r.number("/metrics/column_height/axis"));
    h.at = r.number("/metrics/column_height/at");
    h.band = r.number("/metrics/column_height/band", 1);
    h.base = r.number("/metrics/column_height/base");
    h.scale = r.number("/metrics/column_height/scale", 1);
  }

  // Cross-field consistency, only once each field is valid on its own.
  if (r.errors.empty()) {
    if (c.density_ratio_min >= c.density_ratio_max)
      r.fail("/stability/density_ratio_min", r.at("/stability/density_ratio_min"), "must be below density_ratio_max");
    for (int a = 0; a < dim; ++a)
      if (c.periodic[a] && c.domain.max[a] - c.domain.min[a] < 3 * 2 * c.h() * (1 + kNeighborSkinFraction))
        r.fail("/domain/periodic/" + std::to_string(a), r.at("/domain/periodic"),
               "periodic axis spans " + std::to_string(c.domain.max[a] - c.domain.min[a]) +
                   " m, needs at least 3 search radii (6.6h = " + std::to_string(6.6 * c.h()) + " m)");
    if (c.neighbors == NeighborStorage::CellScan && c.material.viscous())
      r.fail("/resolution/neighbors", r.at("/resolution/neighbors"),
             "cell_scan needs an inviscid material (newtonian, viscosity 0): the viscous terms walk a stored list");
    if (c.sound_speed == 0 && !(c.c0() > 0))
      r.fail("/fluid/sound_speed", nullptr, "c0 = factor*sqrt(2 g H) is 0 (no gravity or depth): give sound_speed");
    for (std::size_t i = 0; i < s.geometry.blocks.size(); ++i) {
      const Box& b = s.geometry.blocks[i].box;
      for (int a = 0; a < dim; ++a)
        if (b.min[a] < c.domain.min[a] || b.max[a] > c.domain.max[a])
          r.fail("/fluid_blocks/" + std::to_string(i), nullptr, "block lies (partly) outside the domain box");
    }
    if (s.run.output_interval > s.run.end_time)
      r.fail("/output/interval", r.at("/output/interval"), "longer than end_time");
    // An axis the metric cannot use: beyond the dimension, or the vertical one for a horizontal quantity.
    if (s.metrics.front.enabled && s.metrics.front.axis >= dim)
      r.fail("/metrics/front/axis", r.at("/metrics/front/axis"), "must be below the dimension (" + std::to_string(dim) + ")");
    if (s.metrics.column_height.enabled && s.metrics.column_height.axis >= dim - 1)
      r.fail("/metrics/column_height/axis", r.at("/metrics/column_height/axis"),
             dim == 2 ? "must be 0 (the horizontal axis in 2-D)" : "must be 0 or 1 (a horizontal axis)");
    // Every row and frame is kept or written: bound their number (memory, disk, and no run that only writes).
    if (s.run.end_time / s.run.output_interval > 1e6)
      r.fail("/output/interval", r.at("/output/interval"),
             "end_time / interval = " + std::to_string(s.run.end_time / s.run.output_interval) + " rows, more than 1e6");
    if (s.run.frame_interval > 0 && s.run.end_time / s.run.frame_interval > 1e5)
      r.fail("/output/frame_interval", r.at("/output/frame_interval"),
             "end_time / frame_interval = " + std::to_string(s.run.end_time / s.run.frame_interval) +
                 " frames, more than 1e5");
  }

  out.violations = std::move(r.errors);
  out.warnings = std::move(warnings);
  out.normalised = std::move(r.norm);
  if (out.violations.empty()) out.scene = std::move(s);
  return out;
}

json parse_json_text(const std::string& text) {
  // The depth first, by a scan that skips strings: the parser itself does not recurse, but what is done
  // with its document does.
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    if (in_string) {
      if (escaped) escaped = false;
      else if (ch == '\\') escaped = true;
      else if (ch == '"') in_string = false;
    } else if (ch == '"') {
      in_string = true;
    } else if (ch == '[' || ch == '{') {
      if (++depth > kMaxJsonDepth)
        throw JsonTextError("arrays and objects nested deeper than " + std::to_string(kMaxJsonDepth) +
                            " levels (at byte " + std::to_string(k) + ")");
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number beyond double's range
    const std::string what = e.what();
    const auto p = what.find("] ");     // drop nlohmann's "[json.exception.parse_error.101] " prefix
    throw JsonTextError(p == std::string::npos ? what : what.substr(p + 2));
  }
}

SceneLoad parse_scene_text(const std::string& text) {
  json doc;
  try {
    doc = parse_json_text(text);
  } catch (const JsonTextError& e) {
    SceneLoad out;
    out.violations.push_back({"", "", std::string("malformed JSON: ") + e.what()});
    return out;
  }
  return parse_scene(doc);
}

SceneLoad load_scene_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    SceneLoad out;
    out.violations.push_back({"", "", "cannot read scene file " + file.string()});
    return out;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scene_text(ss.str());
}

std::string format_violations(const std::vector<Violation>& v) {
  std::ostringstream s;
  for (const auto& e : v) {
    s << (e.pointer.empty() ? "(document)" : e.pointer) << ": " << e.message;
    if (!e.value.empty()) s << " (got " << e.value << ")";
    s << "\n";
  }
  return s.str();
}

std::string describe_scene(const Scene& s) {
  // Counted up to 2e7: past that the count of the walls (a hash of every point) costs seconds and GB, and
  // the description only needs to say the scene is that large.
  constexpr std::size_t kCountLimit = 20'000'000;
  const auto n = count_particles(s.solver, s.geometry, kCountLimit);
  const auto& c = s.solver;
  const double dt = c.cfl * c.h() / c.c0();  // at rest the Courant limit governs
  std::ostringstream o;
  o.precision(4);
  o << "Scene '" << s.name << "' (" << c.dim << "-D): ";
  if (n.over_limit)
    o << "more than " << kCountLimit << " particles (at least " << n.fluid << " fluid and " << n.boundary << " boundary)";
  else
    o << n.fluid << " fluid and " << n.boundary << " boundary particles";
  o << " at dx = " << c.dx << " m, h = " << c.h() << " m (h/dx = " << c.h_factor
    << "); c0 = " << c.c0() << " m/s, first time step about " << dt << " s (Courant limit, C = " << c.cfl
    << "), so reaching " << s.run.end_time << " s takes at least " << static_cast<long long>(s.run.end_time / dt)
    << " steps if the flow stays slow; material ";
  if (c.material.model == MaterialModel::BinghamMohrCoulomb)
    o << "bingham_mohr_coulomb (c = " << c.material.bingham.cohesion << " Pa, tan phi = " << c.material.bingham.tan_phi
      << ", mu_B = " << c.material.bingham.plastic_viscosity << " Pa s, m = " << c.material.bingham.m
      << " s), " << (c.material.treatment == ViscosityTreatment::Implicit
                         ? std::string("implicit viscosity (CG)")
                         : "explicit with mu_eq capped at " + std::to_string(c.viscosity_cap()) + " Pa s")
      << ".";
  else if (c.material.viscosity > 0)
    o << "newtonian, mu = " << c.material.viscosity << " Pa s.";
  else
    o << "inviscid.";
  // The snow's mass against what its blocks' volume holds: a node lattice (the Kato release) has one more
  // point per axis than the volume has cells, +10.3 % for the paper's 31^3, and more for a thin block.
  if (!n.over_limit && n.fluid > 0) {
    const double mass = static_cast<double>(n.fluid) * c.particle_mass();
    double volume = 0;
    for (const auto& b : s.geometry.blocks) {
      double v = 1;
      for (int a = 0; a < c.dim; ++a) v *= b.box.max[a] - b.box.min[a];
      volume += v;
    }
    o << " Fluid mass " << mass << (c.dim == 3 ? " kg" : " kg/m") << " (" << n.fluid << " particles of rho0 dx^"
      << c.dim << ")";
    const double ratio = mass / (c.rho0 * volume);
    if (volume > 0 && std::abs(ratio - 1) > 0.005) {
      o.precision(3);
      o << "; the blocks' volume at rho0 holds " << c.rho0 * volume << (c.dim == 3 ? " kg" : " kg/m") << " ("
        << std::showpos << 100 * (ratio - 1) << std::noshowpos << " %"
        << (std::any_of(s.geometry.blocks.begin(), s.geometry.blocks.end(), [](const auto& b) { return b.nodes; })
                ? ": a node lattice has one more point per axis)"
                : ")");
    }
    o << ".";
  }
  return o.str();
}

}  // namespace snowsph
