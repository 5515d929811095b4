// Stiff and extreme cases (issue 5, docs/stability.md): the stability monitor's warnings, the validation of
// degenerate scenes, degenerate scenes that are legitimate runs, and a reduced one-factor-at-a-time sweep
// around Kato A (the full sweep is scenes/studies/stability.json).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>

#include "scene_fixture.hpp"
#include "snowsph/stability_monitor.hpp"
#include "snowsph/summary_json.hpp"

using namespace snowsph;
using nlohmann::json;

namespace {

using test::scene_doc;

SceneLoad patched(const std::string& name, const json& patch) {
  json doc = scene_doc(name);
  doc.merge_patch(patch);
  return parse_scene(doc);
}

const Violation* violation_at(const SceneLoad& l, const std::string& ptr) {
  for (const auto& v : l.violations)
    if (v.pointer == ptr) return &v;
  return nullptr;
}

// One fluid particle of mass 1 kg at rest density, for hand-made states.
Particles one_particle(const Vec3& x, const Vec3& v, double rho = 1000) {
  Particles P;
  P.add(x, v, rho, 1.0, Kind::Fluid);
  return P;
}

SolverConfig config_3d() {
  SolverConfig c;
  c.dim = 3;
  c.dx = 0.01;
  c.rho0 = 1000;
  c.reference_depth = 0.1;  // c0 = 10 sqrt(2 g 0.1) = 14.0 m/s
  c.domain = {Vec3{-10, -10, -10}, Vec3{10, 10, 10}};
  return c;
}

bool all_finite(const json& j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_object() || j.is_array())
    for (const auto& v : j) if (!all_finite(v)) return false;
  return true;
}

}  // namespace

// u(rho) is the work the Tait pressure does: zero at rho0, positive either side, c0^2 e^2 / 2 for small e,
// and equal to a numerical integral of P/rho^2.
TEST(StabilityMonitor, ElasticEnergyIsTheTaitWork) {
  const SolverConfig c = config_3d();
  const StabilityMonitor m(c);
  EXPECT_NEAR(m.elastic_energy(c.rho0), 0.0, 1e-12);
  EXPECT_GT(m.elastic_energy(0.99 * c.rho0), 0.0);
  EXPECT_GT(m.elastic_energy(1.01 * c.rho0), 0.0);
  const double e = 1e-3, c0 = c.c0();
  EXPECT_NEAR(m.elastic_energy((1 + e) * c.rho0), 0.5 * c0 * c0 * e * e, 2e-2 * 0.5 * c0 * c0 * e * e);
  // Simpson's rule on [rho0, 1.1 rho0].
  const int n = 1000;
  const double a = c.rho0, b = 1.1 * c.rho0, hstep = (b - a) / n;
  auto f = [&](double r) { return c.tait_B() * (std::pow(r / c.rho0, c.gamma) - 1) / (r * r); };
  double s = f(a) + f(b);
  for (int k = 1; k < n; ++k) s += (k % 2 ? 4 : 2) * f(a + k * hstep);
  EXPECT_NEAR(m.elastic_energy(b), s * hstep / 3, 1e-8 * m.elastic_energy(b));
}

// Falling: KE gained = PE lost, so no energy growth and no warning.
TEST(StabilityMonitor, FreeFallIsNotEnergyGrowth) {
  const SolverConfig c = config_3d();
  StabilityMonitor m(c);
  const double g = 9.81;
  for (int k = 0; k <= 10; ++k) {
    const double t = 0.03 * k;  // to 0.3 s: 2.9 m/s, Mach 0.21 of c0 = 14 m/s
    m.sample(one_particle({0, 0, 1 - 0.5 * g * t * t}, {0, 0, -g * t}), t, k);
  }
  EXPECT_TRUE(m.warnings().empty());
  EXPECT_NEAR(m.stats().energy_change, 0.0, 1e-9);
  EXPECT_NEAR(m.stats().max_kinetic_energy, 0.5 * std::pow(g * 0.3, 2), 1e-9);
}

// Speed from nowhere (no fall) is energy growth: warned with time, step, value and limit; later samples over
// the limit are counted, not repeated.
TEST(StabilityMonitor, EnergyGainWithoutForcingIsWarned) {
  const SolverConfig c = config_3d();
  StabilityMonitor m(c);
  m.sample(one_particle({0, 0, 0}, {0, 0, 0}), 0.0, 0);
  m.sample(one_particle({0, 0, 0}, {0.01, 0, 0}), 0.1, 10);  // 5e-5 J, below 5 % of m g dx = 4.9e-3 J
  EXPECT_TRUE(m.warnings().empty());
  m.sample(one_particle({0, 0, 0}, {1, 0, 0}), 0.2, 20);     // 0.5 J
  m.sample(one_particle({0, 0, 0}, {2, 0, 0}), 0.3, 30);     // 2 J
  ASSERT_EQ(m.warnings().size(), 1u);
  const StabilityWarning& w = m.warnings()[0];
  EXPECT_EQ(w.quantity, "energy_growth");
  EXPECT_EQ(w.step, 20);
  EXPECT_DOUBLE_EQ(w.time, 0.2);
  EXPECT_NEAR(w.value, 0.5, 1e-12);
  EXPECT_NEAR(w.limit, 0.05 * 0.5, 1e-12);  // the scale is now the kinetic energy seen
  EXPECT_EQ(w.samples, 2);
  EXPECT_NEAR(w.worst_value, 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(w.worst_time, 0.3);
  const json col = json(m.columns());
  EXPECT_TRUE(all_finite(col));
}

// Mach above 0.3 and a density ratio 80 % of the way to its bound are warned (and not before).
TEST(StabilityMonitor, MachAndDensityRatioWarnings) {
  SolverConfig c = config_3d();
  c.gravity = {0, 0, 0};
  c.sound_speed = 10;
  StabilityMonitor m(c);
  m.sample(one_particle({0, 0, 0}, {2.9, 0, 0}, 1.19 * c.rho0), 0.0, 0);  // Mach 0.29, 1.19 < 1.2
  EXPECT_TRUE(m.warnings().empty());
  m.sample(one_particle({0.1, 0, 0}, {3.1, 0, 0}, 1.21 * c.rho0), 0.1, 5);
  ASSERT_EQ(m.warnings().size(), 3u);  // mach, density_ratio_max, and the kinetic energy it gained
  EXPECT_EQ(m.warnings()[0].quantity, "mach");
  EXPECT_NEAR(m.warnings()[0].value, 0.31, 1e-12);
  EXPECT_EQ(m.warnings()[1].quantity, "density_ratio_max");
  EXPECT_NEAR(m.warnings()[1].limit, 1.2, 1e-12);  // 1 + 0.8 (1.25 - 1)
  EXPECT_EQ(m.warnings()[2].quantity, "energy_growth");
  StabilityMonitor low(c);
  low.sample(one_particle({0, 0, 0}, {0, 0, 0}, 0.83 * c.rho0), 0.0, 0);  // below 1 - 0.8 (1 - 0.8) = 0.84
  ASSERT_EQ(low.warnings().size(), 1u);
  EXPECT_EQ(low.warnings()[0].quantity, "density_ratio_min");
  EXPECT_NEAR(low.stats().max_mach, 0.0, 1e-15);
}

// Snow removed between samples (the loss rule) takes its energy with it (with absolute potential energies the
// removal of particle 1 would be a 4.9 J jump), and a periodic wrap is a small step, not a jump in potential
// energy: neither looks like growth.
TEST(StabilityMonitor, LostParticlesAndPeriodicWrapsAreNotEnergy) {
  SolverConfig c = config_3d();
  c.gravity = {-9.81, 0, 0};  // along the periodic axis, as on an incline
  c.periodic = {true, false, false};
  c.domain = {Vec3{0, -1, -1}, Vec3{1, 1, 1}};
  StabilityMonitor m(c);
  Particles P;
  P.add({0.01, 0, 0}, {-1, 0, 0}, 1000, 1.0, Kind::Fluid);
  P.add({0.5, 0, 0}, {0, 0, 0}, 1000, 1.0, Kind::Fluid);
  m.sample(P, 0.0, 0);
  // Particle 0 moves 0.02 m along gravity, wrapping to x = 0.99, and gains the speed free fall gives over 0.02 m.
  Particles Q;
  const double v1 = std::sqrt(1 + 2 * 9.81 * 0.02);
  Q.add({0.99, 0, 0}, {-v1, 0, 0}, 1000, 1.0, Kind::Fluid);
  m.sample(Q, 0.01, 1);  // particle 1 is gone
  EXPECT_TRUE(m.warnings().empty());
  EXPECT_NEAR(m.stats().energy_change, 0.0, 1e-9);
}

// A real run that should be quiet: still water for 0.5 s. The summary carries "warnings" (none) and the
// monitor's extremes; the energy changes by less than 5 % of its scale.
TEST(StabilityMonitor, StillWaterRunRaisesNoWarning) {
  Scene s = test::load_scene("still-water-2d.json", {{"end_time", 0.5}});
  RunOptions opt;
  const RunResult r = run_scene(s, opt);
  ASSERT_EQ(r.status, RunStatus::Completed);
  const json sum = run_summary(s, r, 1);
  ASSERT_TRUE(sum.contains("warnings"));
  for (const auto& w : sum["warnings"]) ADD_FAILURE() << w.dump();
  const json& st = sum["stability"];
  std::printf("still water 2-D, 0.5 s: max Mach %.3g, energy change %.3g J, max growth %.3g J of scale %.3g J\n",
              st["max_mach"].get<double>(), st["energy_change_J"].get<double>(),
              st["max_energy_growth_J"].get<double>(), st["energy_scale_J"].get<double>());
  EXPECT_LT(st["max_energy_growth_J"].get<double>(), 0.05 * st["energy_scale_J"].get<double>());
  EXPECT_EQ(st["samples"].get<std::int64_t>(), static_cast<std::int64_t>(r.series.size()));
  EXPECT_TRUE(all_finite(sum));
  // The series carries the monitor's columns.
  ASSERT_FALSE(r.series.empty());
  EXPECT_EQ(r.series.back()[r.series.back().size() - 3].first, "mach");
}

// ---- Validation: degenerate scenes rejected before any particle is made, with the field named. ----

TEST(StabilityValidation, ReleaseBlockIntersectingTheSlopeIsRejected) {
  // 0.3 m cube on the 45 deg slope: its upslope bottom edge is 0.15 m higher up the slope than its centre.
  const SceneLoad low = patched("kato-a-preview.json", {{"flume", {{"release", {{"height", 0.1}}}}}});
  ASSERT_FALSE(low.ok());
  const Violation* v = violation_at(low, "/flume/release/height");
  ASSERT_NE(v, nullptr) << format_violations(low.violations);
  EXPECT_NE(v->message.find("intersects the slope"), std::string::npos) << v->message;
  EXPECT_NE(v->message.find("at least 0.15"), std::string::npos) << v->message;
  EXPECT_TRUE(patched("kato-a-preview.json", {{"flume", {{"release", {{"height", 0.0}}}}}}).violations.size() == 1);
  EXPECT_TRUE(patched("kato-a-preview.json", {{"flume", {{"release", {{"height", 0.15}}}}}}).ok());  // touching
  // A steep slope needs more: at 75 deg the default 0.55 m is too low.
  const SceneLoad steep = patched("kato-a-preview.json", {{"flume", {{"slope_angle_deg", 75}}}});
  EXPECT_NE(violation_at(steep, "/flume/release/height"), nullptr);
  // Flat is a flume (a block dropped on a plate); vertical is not (the surface is no function of x).
  EXPECT_TRUE(patched("kato-a-preview.json", {{"flume", {{"slope_angle_deg", 0}}}}).ok());
  EXPECT_NE(violation_at(patched("kato-a-preview.json", {{"flume", {{"slope_angle_deg", 90}}}}), "/flume/slope_angle_deg"),
            nullptr);
}

TEST(StabilityValidation, ReleaseBlockInsideAnObstacleIsRejected) {
  // Case B's stakes start 0.15 m past the corner (x = 2.70 m) and stand 0.15 m tall.
  const SceneLoad l = patched("kato-b-preview.json",
                              {{"flume", {{"release", {{"upslope_edge", 2.6}, {"height", 0.05}}}}}});
  ASSERT_FALSE(l.ok());
  EXPECT_NE(violation_at(l, "/flume/release/upslope_edge"), nullptr) << format_violations(l.violations);
  EXPECT_EQ(violation_at(l, "/flume/release/height"), nullptr) << format_violations(l.violations);
}

TEST(StabilityValidation, ReleaseBlockBesideTheFlumeOrBelowTheResolutionIsRejected) {
  // The release height is taken from the surface below the block's centre: the centre must lie over the flume
  // (from x = 0 at its top edge to its end). 100 m upslope, the block began 100 m up in the air and its run
  // failed when the simulation was built (session 29's parameter sweep).
  for (double edge : {-100.0, -0.16, 100.0}) {
    const SceneLoad l = patched("kato-a-preview.json", {{"flume", {{"release", {{"upslope_edge", edge}}}}}});
    ASSERT_FALSE(l.ok()) << edge;
    const auto* v = violation_at(l, "/flume/release/upslope_edge");
    ASSERT_NE(v, nullptr) << format_violations(l.violations);
    EXPECT_NE(v->message.find("must lie over the flume"), std::string::npos) << v->message;
  }
  // A release thinner than dx/2 is below the resolution (as a fluid block is): a 1 mm slab at dx = 0.02 m was one
  // layer of nodes carrying 23 times its snow.
  const SceneLoad thin = patched("kato-a-preview.json", {{"flume", {{"release", {{"size", {0.3, 0.3, 0.001}}}}}}});
  const auto* t = violation_at(thin, "/flume/release/size/2");
  ASSERT_NE(t, nullptr) << format_violations(thin.violations);
  EXPECT_NE(t->message.find("below the resolution"), std::string::npos) << t->message;
  EXPECT_TRUE(patched("kato-a-preview.json", {{"flume", {{"release", {{"size", {0.3, 0.3, 0.011}}}}}}}).ok());
  // Half the block beyond the top edge, its centre on it: accepted (the check is on the centre only).
  EXPECT_TRUE(patched("kato-a-preview.json", {{"flume", {{"release", {{"upslope_edge", -0.15}, {"height", 0.7}}}}}}).ok());
}

TEST(StabilityValidation, DegenerateFluidBlocksAreRejected) {
  json doc = scene_doc("dambreak-2d.json");
  const json block = doc["fluid_blocks"][0];
  // All particles at one point: the same block twice (or any overlap) puts particles on top of each other.
  json twice = doc;
  twice["fluid_blocks"].push_back(block);
  SceneLoad l = parse_scene(twice);
  ASSERT_NE(violation_at(l, "/fluid_blocks/1"), nullptr) << format_violations(l.violations);
  EXPECT_NE(violation_at(l, "/fluid_blocks/1")->message.find("overlaps /fluid_blocks/0"), std::string::npos);
  // Side by side is fine.
  json beside = doc;
  beside["fluid_blocks"].push_back({{"min", {0.05715, 0}}, {"max", {0.1143, 0.1143}}});
  EXPECT_TRUE(parse_scene(beside).ok()) << format_violations(parse_scene(beside).violations);
  // A block thinner than dx/2 makes no particle.
  json thin = doc;
  thin["fluid_blocks"][0]["max"][1] = 0.0005;
  l = parse_scene(thin);
  ASSERT_NE(violation_at(l, "/fluid_blocks/0/max/1"), nullptr) << format_violations(l.violations);
  EXPECT_NE(violation_at(l, "/fluid_blocks/0/max/1")->message.find("makes no particles"), std::string::npos);
  // Across the tank wall, or inside a solid box.
  json across = doc;
  across["fluid_blocks"][0]["min"][0] = -0.02;
  EXPECT_NE(violation_at(parse_scene(across), "/fluid_blocks/0"), nullptr);
  json inside = doc;
  inside["walls"].push_back({{"type", "solid_box"}, {"min", {0.02, 0.02}}, {"max", {0.04, 0.04}}});
  EXPECT_NE(violation_at(parse_scene(inside), "/fluid_blocks/0"), nullptr);
  // Above an open tank is fine.
  json above = doc;
  above["fluid_blocks"][0]["min"][1] = 0.2;
  above["fluid_blocks"][0]["max"][1] = 0.3;
  EXPECT_TRUE(parse_scene(above).ok()) << format_violations(parse_scene(above).violations);
}

TEST(StabilityValidation, ZeroGravityNeedsAGivenSoundSpeed) {
  const SceneLoad l = patched("kato-a-preview.json", {{"gravity", {0, 0, 0}}});
  ASSERT_NE(violation_at(l, "/fluid/sound_speed"), nullptr) << format_violations(l.violations);
  EXPECT_TRUE(patched("kato-a-preview.json", {{"gravity", {0, 0, 0}}, {"fluid", {{"sound_speed", 24.3}}}}).ok());
}

// A run only writing rows is refused; and the run driver no longer steps its next output time up one tiny
// interval at a time (with 1e-20 s that loop never ended: the sum stops moving below the rounding of t).
TEST(StabilityValidation, OutputIntervalsBoundTheRowCount) {
  EXPECT_NE(violation_at(patched("kato-a-preview.json", {{"output", {{"interval", 1e-7}}}}), "/output/interval"), nullptr);
  EXPECT_NE(violation_at(patched("kato-a-preview.json", {{"output", {{"frame_interval", 1e-6}}}}), "/output/frame_interval"),
            nullptr);
  Scene s = test::load_scene("still-water-2d.json", {{"limits", {{"max_steps", 20}}}});
  s.run.output_interval = 1e-20;  // past the check, as a caller building a Scene by hand could
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = run_scene(s, RunOptions{});
  EXPECT_EQ(r.status, RunStatus::LimitReached);
  EXPECT_EQ(r.series.size(), 21u);  // one row per step, and the start
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
}

// ---- Degenerate scenes that are legitimate runs. ----

namespace {

// Kato A on a short, narrow flume at dx = 0.04 m, the snow released 1 cm above the slope at its upslope edge
// (it lands at about 0.18 s): 729 snow and about 1,400 boundary particles, a few seconds per run.
json small_flume(double end_time) {
  return {{"end_time", end_time}, {"resolution", {{"dx", 0.04}}}, {"output", {{"interval", 0.01}, {"frame_interval", 0}}},
          {"limits", {{"max_wall_seconds", 60}}},
          {"flume", {{"slope_length", 1.2}, {"runout_length", 0.6}, {"width", 0.6}, {"release", {{"height", 0.16}}}}}};
}

struct Outcome {
  RunResult r;
  json summary;
  Scene scene;
};

Outcome run_patch(json patch) {
  json p = small_flume(0.25);
  p.merge_patch(patch);
  Outcome o{RunResult{}, json{}, test::load_scene("kato-a-preview.json", p)};
  RunOptions opt;
  opt.threads = 1;
  o.r = run_scene(o.scene, opt);
  o.summary = run_summary(o.scene, o.r, 1);
  return o;
}

}  // namespace

TEST(StabilityRuns, OneParticleFallsAndSlides) {
  // One cell of the cell-centred lattice at dx = 0.04 m. (Until session 29 a 0.01 m block on the node lattice:
  // one node, 64 times the block's snow; a release thinner than dx/2 is now refused as below the resolution.)
  const Outcome o = run_patch(
      {{"flume", {{"release", {{"size", {0.04, 0.04, 0.04}}, {"lattice", "cells"}, {"height", 0.05}}}}}});
  EXPECT_EQ(o.r.fluid_particles, 1u);
  EXPECT_EQ(o.r.status, RunStatus::Completed) << o.summary["diagnostic"].dump();
  EXPECT_TRUE(all_finite(o.summary));
  EXPECT_NEAR(o.r.final_mass + o.r.lost_mass, o.r.initial_mass, 1e-12 * o.r.initial_mass);
}

TEST(StabilityRuns, ZeroGravityWithASoundSpeedStaysAtRest) {
  const Outcome o = run_patch({{"gravity", {0, 0, 0}}, {"fluid", {{"sound_speed", 24.3}}}, {"end_time", 0.1}});
  ASSERT_EQ(o.r.status, RunStatus::Completed) << o.summary["diagnostic"].dump();
  EXPECT_GT(o.r.steps, 10);
  EXPECT_EQ(o.r.stability.max_kinetic_energy, 0.0);  // nothing pushes a lattice at rho0 with no gravity
  EXPECT_TRUE(o.r.warnings.empty());
}

// Bypassing the scene check: every particle at one point. No pressure gradient between coincident particles
// (grad W = 0 at r = 0), so the pile falls as one body, finite throughout.
TEST(StabilityRuns, AllParticlesAtOnePointStayFinite) {
  SolverConfig c = config_3d();
  c.domain = {Vec3{-1, -1, -1}, Vec3{1, 1, 1}};
  Particles P;
  for (int k = 0; k < 50; ++k) P.add({0, 0, 0}, {0, 0, 0}, c.rho0, c.particle_mass(), Kind::Fluid);
  Simulation sim(c, P, 1);
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(sim.step()) << sim.diagnostic()->message();
  for (std::size_t i = 0; i < sim.particles().size(); ++i) {
    ASSERT_TRUE(isfinite(sim.particles().x[i]));
    EXPECT_NEAR(sim.particles().v[i].z, -9.81 * sim.time(), 1e-9);
  }
}

// ---- The reduced sweep: one factor at a time around Kato A, the extremes of each range. ----
// Every case must end `completed` (bounded kinetic energy, density within bounds, mass conserved with losses
// counted) or `unstable` with a full diagnostic; never a NaN, a crash or a hang (60 s wall cap per case).
// All 16 complete today (docs/stability.md), the stiff end (m = 1e5 s, mu_B = 1e6 Pa s, implicit viscosity)
// included, and each is required to: a case that became unstable would be a change to look at, not a pass.
TEST(StabilitySweep, ReducedSweepAroundKatoA) {
  struct Case { const char* name; json patch; bool must_complete; };
  const std::vector<Case> cases = {
      {"base", json::object(), true},
      {"papanastasiou_m=1", {{"material", {{"papanastasiou_m", 1}}}}, true},
      {"papanastasiou_m=1e5", {{"material", {{"papanastasiou_m", 1e5}}}}, true},
      {"plastic_viscosity=1e-3", {{"material", {{"plastic_viscosity", 1e-3}}}}, true},
      {"plastic_viscosity=1e6", {{"material", {{"plastic_viscosity", 1e6}}}}, true},
      {"tan_phi=0", {{"material", {{"tan_phi", 0}}}}, true},
      {"tan_phi=2", {{"material", {{"tan_phi", 2}}}}, true},
      {"cohesion=1e4", {{"material", {{"cohesion", 1e4}}}}, true},
      {"slope=0", {{"flume", {{"slope_angle_deg", 0}}}}, true},
      {"slope=89", {{"flume", {{"slope_angle_deg", 89}, {"release", {{"upslope_edge", 0.05}, {"height", 0.2}}}}}}, true},
      {"height=1", {{"flume", {{"release", {{"height", 1.0}}}}}, {"end_time", 0.55}}, true},
      {"sound_speed_factor=5", {{"fluid", {{"sound_speed_factor", 5}}}}, true},
      {"sound_speed_factor=40", {{"fluid", {{"sound_speed_factor", 40}}}}, true},
      {"dx=0.05", {{"resolution", {{"dx", 0.05}}}}, true},
      {"h/dx=1.0", {{"resolution", {{"h_factor", 1.0}}}}, true},
      {"h/dx=2.0", {{"resolution", {{"h_factor", 2.0}}}}, true},
  };
  std::printf("%-24s %-10s %6s %7s %9s %7s %11s %s\n", "case", "status", "steps", "wall s", "max KE J", "Mach",
              "CG mean/max", "warnings / diagnostic");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const Outcome o = run_patch(c.patch);
    const RunResult& r = o.r;
    std::string notes;
    for (const auto& w : r.warnings) notes += w.quantity + " ";
    if (r.diagnostic) notes += "| " + r.diagnostic->message();
    const double cg_mean = r.viscous.solves ? static_cast<double>(r.viscous.iterations) / r.viscous.solves : 0.0;
    std::printf("%-24s %-10s %6lld %7.2f %9.3g %7.3f %6.1f/%-4d %s\n", c.name, to_string(r.status),
                static_cast<long long>(r.steps), r.wall_seconds, r.stability.max_kinetic_energy, r.stability.max_mach,
                cg_mean, r.viscous.max_iterations, notes.c_str());
    EXPECT_TRUE(all_finite(o.summary));
    ASSERT_TRUE(r.status == RunStatus::Completed || r.status == RunStatus::Unstable) << to_string(r.status);
    if (c.must_complete) { EXPECT_EQ(r.status, RunStatus::Completed) << (r.diagnostic ? r.diagnostic->message() : ""); }
    if (r.status == RunStatus::Unstable) {
      ASSERT_TRUE(r.diagnostic);
      EXPECT_FALSE(r.diagnostic->quantity.empty());
      EXPECT_FALSE(r.diagnostic->limit.empty());
      EXPECT_GT(r.diagnostic->time, 0);
      continue;
    }
    // Completed: mass conserved (what left the flume is counted), density within the bounds, kinetic energy
    // below all the potential energy the snow had above the lowest point it can reach before removal.
    EXPECT_NEAR(r.final_mass + r.lost_mass, r.initial_mass, 1e-12 * r.initial_mass);
    EXPECT_GE(r.stability.density_ratio_min, o.scene.solver.density_ratio_min);
    EXPECT_LE(r.stability.density_ratio_max, o.scene.solver.density_ratio_max);
    const Flume& f = *o.scene.flume;
    const double drop = f.release_box()[1].z + f.loss_depth + 2 * o.scene.solver.dx;
    EXPECT_LE(r.stability.max_kinetic_energy, r.initial_mass * o.scene.solver.g_magnitude() * drop);
    EXPECT_GE(r.sim_time, o.scene.run.end_time * (1 - 1e-9));  // the last step may pass the end time
    EXPECT_LE(r.sim_time, o.scene.run.end_time + r.dt.max);
  }
}
