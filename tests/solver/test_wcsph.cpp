// WCSPH core validation with water: still water (hydrostatic pressure), the Martin & Moyce (1952) dam break
// in 2-D and 3-D, thread-count independence and the unstable-run diagnostics.
#include <gtest/gtest.h>

#include <iomanip>
#include <sstream>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "scene_fixture.hpp"
#include "snowsph/simulation.hpp"
#include "snowsph/verification.hpp"

using namespace snowsph;
using snowsph::test::load_scene;
using nlohmann::json;

namespace {

struct StillWaterResult { double pressure_l2; double ke_first_quarter, ke_last_quarter; bool crossed; double mass0, mass1; };

// Runs a still-water scene; pressure error over fluid deeper than two particle layers below the initial top.
StillWaterResult still_water(const std::string& scene_file) {
  const Scene s = load_scene(scene_file);
  Simulation sim(s.solver, build_particles(s.solver, s.geometry), 2);
  const int up = s.solver.dim - 1;
  const double H = s.geometry.blocks[0].box.max[up], dx = s.solver.dx, g = s.solver.g_magnitude();
  const Box tank = s.geometry.walls[0].box;
  std::vector<double> ke;
  StillWaterResult r{};
  r.mass0 = sim.total_mass();
  double next = 0;
  while (sim.time() < s.run.end_time) {
    EXPECT_TRUE(sim.step()) << (sim.diagnostic() ? sim.diagnostic()->message() : "");
    if (sim.diagnostic()) break;
    if (sim.time() >= next) { ke.push_back(sim.kinetic_energy()); next += s.run.output_interval; }
  }
  const auto& P = sim.particles();
  const std::vector<double> pressure = sim.pressure();
  std::vector<Vec3> x;
  std::vector<double> p;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (!P.is_fluid(i)) continue;
    for (int a = 0; a < s.solver.dim; ++a)  // the first boundary row lies dx/2 outside each wall face
      if (P.x[i][a] < tank.min[a] - 0.5 * dx || P.x[i][a] > tank.max[a] + 0.5 * dx) r.crossed = true;
    x.push_back(P.x[i]);
    p.push_back(pressure[i]);
  }
  // The same norm as `snowsph study`'s still_water_pressure (verification.hpp): fluid deeper than 2 dx.
  r.pressure_l2 = hydrostatic_pressure_error(x, p, up, H, s.solver.rho0, g, 2 * dx).value_or(INFINITY);
  const std::size_t q = ke.size() / 4;
  for (std::size_t k = 0; k < q; ++k) { r.ke_first_quarter += ke[k] / q; r.ke_last_quarter += ke[ke.size() - 1 - k] / q; }
  r.mass1 = sim.total_mass();
  return r;
}

}  // namespace

// The still-water criteria: pressure within 5 % of rho0 g d, no wall crossed, the start-up transient's kinetic
// energy dying away, mass exact.
void check_still_water(const char* scene, const char* label) {
  const auto r = still_water(scene);
  std::printf("still water %s: pressure relative L2 error %.4f, KE first/last quarter %.3g / %.3g J\n", label,
              r.pressure_l2, r.ke_first_quarter, r.ke_last_quarter);
  EXPECT_LE(r.pressure_l2, 0.05);
  EXPECT_FALSE(r.crossed);
  EXPECT_LT(r.ke_last_quarter, 0.75 * r.ke_first_quarter);
  EXPECT_EQ(r.mass0, r.mass1);
}

TEST(StillWater, Hydrostatic2D) { check_still_water("still-water-2d.json", "2-D"); }
TEST(StillWater, Hydrostatic3D) { check_still_water("still-water-3d.json", "3-D"); }

namespace {
// RMS of (Z_sph - Z_ref) over the Martin & Moyce front table, for a column of width a: the norm of
// `snowsph study`'s dambreak_martin_moyce (verification.hpp).
double front_rms(const RunResult& res, double a, double g, const char* table = "martin-moyce-1952-front.csv") {
  std::vector<double> t, Z;
  for (const auto& row : res.series)
    for (const auto& [k, v] : row) {
      if (k == "t_s") t.push_back(v);
      if (k == "front_Z") Z.push_back(v);
    }
  const ErrorValue e = front_rms_error(t, Z, read_reference_table(std::string(SNOWSPH_TEST_DATA) + "/" + table),
                                       std::sqrt(2 * g / a));
  EXPECT_TRUE(e.value) << e.reason;
  return e.value.value_or(INFINITY);
}
}  // namespace

// Runs a dam-break scene at column width a and a/dx = n up to T = 3.4 (past the table's last point); checks
// completion, exact mass conservation and the RMS band; returns the run.
RunResult dam_break(const char* scene, double a, int n, const char* label) {
  const double t_end = 3.4 / std::sqrt(2 * 9.81 / a);
  const Scene s = load_scene(scene, {{"end_time", t_end}, {"resolution", {{"dx", a / n}}}});
  RunOptions opt;
  opt.threads = 2;
  const RunResult res = run_scene(s, opt);
  EXPECT_EQ(res.status, RunStatus::Completed) << (res.diagnostic ? res.diagnostic->message() : "");
  if (res.status != RunStatus::Completed) return res;
  const double rms = front_rms(res, a, 9.81);
  const double rms_ko = front_rms(res, a, 9.81, "koshizuka-oka-1996-front.csv");
  std::printf("dam break %s a/dx = %d: RMS front error vs Martin & Moyce %.4f, vs Koshizuka & Oka %.4f (%zu fluid, %zu boundary)\n",
              label, n, rms, rms_ko, res.fluid_particles, res.boundary_particles);
  EXPECT_LE(rms, 0.15);
  EXPECT_EQ(res.initial_mass, res.final_mass);  // exactly: particles are neither made nor lost
  return res;
}

TEST(DamBreak, MartinMoyce2D) {
  // Test resolution a/dx = 20 (docs/validation.md has the finer levels).
  const RunResult res = dam_break("dambreak-2d.json", 0.05715, 20, "2-D");
  // The front only advances before it reaches the far wall.
  double prev = 0;
  for (const auto& row : res.series) {
    ASSERT_EQ(row[8].first, "front_Z");
    EXPECT_GE(row[8].second, prev - 1e-9) << "t = " << row[0].second;
    prev = row[8].second;
  }
}

TEST(DamBreak, MartinMoyce3D) {
  // The demo scene's geometry (a = 0.1 m column in a channel as wide as the column) at its a/dx = 12.
  dam_break("dambreak-3d.json", 0.1, 12, "3-D");
}

TEST(Simulation, ResultsIndependentOfThreadCount) {
  const Scene s = load_scene("dambreak-2d.json", {{"resolution", {{"dx", 0.05715 / 10}}}});
  Simulation one(s.solver, build_particles(s.solver, s.geometry), 1);
  Simulation two(s.solver, build_particles(s.solver, s.geometry), 2);
  for (int k = 0; k < 300; ++k) { ASSERT_TRUE(one.step()); ASSERT_TRUE(two.step()); }
  ASSERT_EQ(one.time(), two.time());
  // Each particle gathers its neighbours in a fixed order, so the results agree to the last bit.
  for (std::size_t i = 0; i < one.particles().size(); ++i) {
    ASSERT_EQ(one.particles().id[i], two.particles().id[i]);
    ASSERT_EQ(one.particles().x[i].x, two.particles().x[i].x);
    ASSERT_EQ(one.particles().x[i].y, two.particles().x[i].y);
  }
}

// The one-pass rates (rates_fused.cpp: float pair loops over whole blocks of 16 lanes, the last block's spare
// lanes padded with zero mass) against the two-pass loops of rates.cpp, in double: those an explicit viscous
// material takes, here with a viscosity of 1e-12 Pa s (its term is some 1e-10 of the others). The water has
// flowed for 30 steps, so pressures, velocities and the wall densities all take part. Every particle's
// density rate and every fluid particle's acceleration, against the scale of the terms summed.
TEST(Simulation, OnePassRatesMatchTheDoubleLoops) {
  const Scene s = load_scene("dambreak-3d.json", {{"resolution", {{"dx", 0.02}}}});
  Simulation flow(s.solver, build_particles(s.solver, s.geometry), 2);
  for (int k = 0; k < 30; ++k) ASSERT_TRUE(flow.step());
  // The flowed state, by id, on freshly built particles (which keep the walls' normals for the viscous run).
  Particles state = build_particles(s.solver, s.geometry);
  const Particles& moved = flow.particles();
  ASSERT_EQ(moved.size(), state.size());
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const std::size_t j = moved.id[i];
    ASSERT_EQ(state.id[j], moved.id[i]);
    state.x[j] = moved.x[i]; state.v[j] = moved.v[i]; state.rho[j] = moved.rho[i];
  }
  SolverConfig ref_cfg = s.solver;
  ref_cfg.material.viscosity = 1e-12;
  ref_cfg.material.treatment = ViscosityTreatment::Explicit;
  ASSERT_TRUE(ref_cfg.material.viscous());
  Simulation fast(s.solver, state, 2), ref(ref_cfg, state, 2);
  fast.compute_rates();
  ref.compute_rates();
  const Particles& P = fast.particles();
  ASSERT_EQ(P.size(), ref.particles().size());
  double drho_scale = 0, acc_scale = 0, speed = 0, drho_err = 0, acc_err = 0, wall_drho = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    ASSERT_EQ(P.id[i], ref.particles().id[i]);  // the same numbering
    const double drho = ref.density_rate()[i];
    drho_scale = std::max(drho_scale, std::abs(drho));
    drho_err = std::max(drho_err, std::abs(fast.density_rate()[i] - drho));
    speed = std::max(speed, norm(P.v[i]));
    if (!P.is_fluid(i)) { wall_drho = std::max(wall_drho, std::abs(drho)); continue; }
    acc_scale = std::max(acc_scale, norm(ref.acceleration(i) - s.solver.gravity));
    acc_err = std::max(acc_err, norm(fast.acceleration(i) - ref.acceleration(i)));
  }
  ASSERT_GT(speed, 0.05);  // the water moves
  ASSERT_GT(drho_scale, 0.0);
  EXPECT_GT(wall_drho, 0.0);  // the walls' continuity rows take part
  // Float pair terms: about 1e-7 of each term, summed over some 60 partners (measured: 6.4e-7 of the scale
  // for the density rate, 6.1e-7 for the acceleration; with the spare lanes keeping their partner's mass,
  // 0.69 and 0.032).
  EXPECT_LT(drho_err, 1e-5 * drho_scale) << "density rate " << drho_err << " of " << drho_scale;
  EXPECT_LT(acc_err, 1e-5 * acc_scale) << "acceleration " << acc_err << " of " << acc_scale;
  std::printf("[ rates ] density rate %.3g of %.3g, acceleration %.3g of %.3g m/s^2\n", drho_err, drho_scale,
              acc_err, acc_scale);
}

// A scene pays only for what it uses: the walls' normal and depth serve the viscous terms' no-slip velocity
// alone, so an inviscid simulation drops them (32 B per particle) and a viscous one keeps one per particle.
TEST(Simulation, OnlyViscousRunsKeepWallNormals) {
  const Scene water = load_scene("dambreak-2d.json", {{"resolution", {{"dx", 0.05715 / 10}}}});
  Simulation w(water.solver, build_particles(water.solver, water.geometry), 1);
  EXPECT_TRUE(w.particles().wall_normal.empty());
  EXPECT_TRUE(w.particles().wall_depth.empty());
  for (int k = 0; k < 30; ++k) ASSERT_TRUE(w.step());  // a renumbering included (every 25 steps)
  EXPECT_TRUE(w.particles().wall_normal.empty());
  const Scene snow = load_scene("incline-60-2d.json");
  ASSERT_TRUE(snow.solver.material.viscous());
  Simulation v(snow.solver, build_particles(snow.solver, snow.geometry), 1);
  EXPECT_EQ(v.particles().wall_normal.size(), v.particles().size());
  EXPECT_EQ(v.particles().wall_depth.size(), v.particles().size());
}

// The Simulation numbers the fluid first, then the walls (the implicit solve's vectors and guesses are sized
// to the fluid on that account), whatever order the particles come in; walls do not move, so their order
// stays as it was set at the start through later renumberings, which gather only the fluid.
TEST(Simulation, NumbersTheFluidFirstAndKeepsTheWallsInPlace) {
  const Scene s = load_scene("dambreak-2d.json", {{"resolution", {{"dx", 0.05715 / 10}}}});
  Particles P = build_particles(s.solver, s.geometry);
  // Interleave: every other particle from the end, so fluid and walls alternate in places.
  std::vector<std::size_t> order;
  for (std::size_t a = 0, b = P.size(); a < b;) {
    order.push_back(--b);
    if (a < b) order.push_back(a++);
  }
  Particles Q;
  for (const std::size_t i : order) {
    Q.add(P.x[i], P.v[i], P.rho[i], P.mass[i], P.kind[i]);
    Q.id.back() = P.id[i];
  }
  const auto fluid_first = [](const Particles& R, std::size_t nf) {
    for (std::size_t i = 0; i < R.size(); ++i)
      if (R.is_fluid(i) != (i < nf)) return false;
    return true;
  };
  ASSERT_FALSE(fluid_first(Q, Q.count(Kind::Fluid)));
  Simulation sim(s.solver, Q, 2);
  const std::size_t nf = sim.fluid_count();
  ASSERT_EQ(nf, Q.count(Kind::Fluid));
  ASSERT_TRUE(fluid_first(sim.particles(), nf));
  const std::vector<std::uint32_t> walls(sim.particles().id.begin() + static_cast<std::ptrdiff_t>(nf),
                                         sim.particles().id.end());
  std::vector<std::uint32_t> fluid(sim.particles().id.begin(), sim.particles().id.begin() + static_cast<std::ptrdiff_t>(nf));
  for (int k = 0; k < 60; ++k) ASSERT_TRUE(sim.step());  // two renumberings (every 25 steps)
  ASSERT_TRUE(fluid_first(sim.particles(), nf));
  EXPECT_EQ(std::vector<std::uint32_t>(sim.particles().id.begin() + static_cast<std::ptrdiff_t>(nf), sim.particles().id.end()),
            walls);
  std::vector<std::uint32_t> fluid_now(sim.particles().id.begin(), sim.particles().id.begin() + static_cast<std::ptrdiff_t>(nf));
  std::sort(fluid.begin(), fluid.end());
  std::sort(fluid_now.begin(), fluid_now.end());
  EXPECT_EQ(fluid_now, fluid);
}

TEST(Simulation, UnstableRunStopsWithDiagnosticAndFiniteState) {
  // A density bound no flow can keep: the run must stop with the bound named, and keep the last good state.
  const Scene s = load_scene("dambreak-2d.json", {{"resolution", {{"dx", 0.05715 / 10}}},
                                                  {"stability", {{"density_ratio_max", 1.0001}}}});
  RunOptions opt;
  const RunResult res = run_scene(s, opt);
  ASSERT_EQ(res.status, RunStatus::Unstable);
  ASSERT_TRUE(res.diagnostic.has_value());
  EXPECT_EQ(res.diagnostic->quantity, "density_ratio");
  EXPECT_GT(res.diagnostic->value, 1.0001);
  EXPECT_GE(res.diagnostic->particle, 0);
  for (const auto& row : res.series)
    for (const auto& [k, v] : row) EXPECT_TRUE(std::isfinite(v)) << k;
}

TEST(Simulation, EscapedParticleIsDiagnosed) {
  // No walls and a domain just around the block: the column falls out of the domain.
  const Scene s = load_scene("dambreak-2d.json", {{"resolution", {{"dx", 0.05715 / 10}}}, {"walls", json::array()},
                                                  {"domain", {{"min", {-0.01, -0.01}}, {"max", {0.07, 0.2}}}}});
  const RunResult res = run_scene(s, RunOptions{});
  ASSERT_EQ(res.status, RunStatus::Unstable);
  EXPECT_EQ(res.diagnostic->quantity, "position");
  EXPECT_NE(res.diagnostic->limit.find("escaped"), std::string::npos);
  // The axis and its bounds are named, and the value is the coordinate beyond them.
  const std::string& lim = res.diagnostic->limit;
  ASSERT_TRUE(lim.rfind("x in [-0.01, 0.07] m", 0) == 0 || lim.rfind("y in [-0.01, 0.2] m", 0) == 0) << lim;
  const double lo = -0.01, hi = lim[0] == 'x' ? 0.07 : 0.2;
  EXPECT_TRUE(res.diagnostic->value < lo || res.diagnostic->value > hi) << res.diagnostic->value << " " << lim;
  // And the message prints it to 9 digits, so that it does not read as the edge itself.
  std::ostringstream v;
  v << std::setprecision(9) << res.diagnostic->value;
  EXPECT_NE(res.diagnostic->message().find("position = " + v.str() + " violates"), std::string::npos)
      << res.diagnostic->message();
}

TEST(Simulation, InviscidSceneMakesOnlyWhatItNeeds) {
  // No walls listed: no boundary particles.
  const Scene s = load_scene("dambreak-2d.json", {{"walls", json::array()}});
  const auto P = build_particles(s.solver, s.geometry);
  EXPECT_EQ(P.count(Kind::Wall), 0u);
  EXPECT_EQ(P.count(Kind::Fluid), 40u * 80u);
}
