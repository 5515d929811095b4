// The Kato et al. (2012) flume scenes (issue 4): geometry, obstacles, boundary skipping, metrics, outputs.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <functional>
#include <numbers>
#include <set>
#include <sstream>

#include "scene_fixture.hpp"
#include "snowsph/avalanche.hpp"
#include "snowsph/flume.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/snapshot_writer.hpp"
#include "snowsph/summary_json.hpp"

namespace snowsph {
namespace {

using nlohmann::json;
using test::load_scene;
using test::scene_doc;

TEST(KatoFlume, ProfileIsContinuousAndProjectionInvertsIt) {
  const FlumeProfile p(45, 3.6, 1.8, 0.2);
  const double d = 0.2 * std::tan(std::numbers::pi / 8);
  EXPECT_NEAR(p.length(), 3.6 + 1.8 - 2 * d + 0.2 * std::numbers::pi / 4, 1e-12);
  EXPECT_NEAR(p.corner_x(), 3.6 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(p.top_z(), 3.6 / std::sqrt(2.0), 1e-12);
  // Continuous position and normal across both fillet tangent points.
  for (double s : {p.s_fillet_start(), p.s_fillet_end()}) {
    EXPECT_LT(norm(p.point(s - 1e-9) - p.point(s + 1e-9)), 1e-8);
    EXPECT_LT(norm(p.normal(s - 1e-9) - p.normal(s + 1e-9)), 1e-7);
  }
  for (double s = 0.05; s < p.length(); s += 0.137) {
    const Vec3 n = p.normal(s);
    EXPECT_NEAR(norm(n), 1.0, 1e-12);
    const Vec3 q = p.point(s);
    EXPECT_NEAR(p.surface_z(q.x), q.z, 1e-9) << "s = " << s;
    for (double h : {0.0, 0.01, 0.05}) {
      const Vec3 a = q + h * n;
      const auto pr = p.project(a.x, a.z);
      EXPECT_NEAR(pr.s, s, 1e-9) << "s = " << s << ", h = " << h;
      EXPECT_NEAR(pr.height, h, 1e-9);
    }
  }
  // Arc length of the fillet: the path is parametrised by distance.
  const double s0 = p.s_fillet_start(), s1 = p.s_fillet_end();
  double len = 0;
  for (int k = 0; k < 1000; ++k) len += norm(p.point(s0 + (s1 - s0) * (k + 1) / 1000) - p.point(s0 + (s1 - s0) * k / 1000));
  EXPECT_NEAR(len, s1 - s0, 1e-6);
}

TEST(KatoFlume, PaperResolutionMakesThePapersParticleCount) {
  const Scene s = load_scene("kato-a.json");
  ASSERT_TRUE(s.flume);
  const auto n = count_particles(s.solver, s.geometry);
  EXPECT_EQ(n.fluid, 29791u);  // 31^3
  EXPECT_GT(n.boundary, 150000u);
  EXPECT_DOUBLE_EQ(s.solver.rho0, 320);
  EXPECT_DOUBLE_EQ(s.solver.material.bingham.tan_phi, 0.87);
  EXPECT_DOUBLE_EQ(s.solver.material.bingham.m, 1000);
  EXPECT_NEAR(s.solver.c0(), 10 * std::sqrt(2 * 9.81 * 0.3), 1e-9);
  EXPECT_DOUBLE_EQ(s.solver.art_visc.alpha, 0.01);
}

TEST(KatoFlume, ObstaclesMakeObstacleParticlesOnlyWhenAsked) {
  for (const char* name : {"kato-a-preview.json", "kato-b-preview.json", "kato-c-preview.json", "kato-d-preview.json"}) {
    const Scene s = load_scene(name);
    const Particles P = build_particles(s.solver, s.geometry);
    const std::size_t obstacle = P.count(Kind::Obstacle);
    if (std::string(name) == "kato-a-preview.json") {
      EXPECT_EQ(obstacle, 0u) << name;
    } else {
      EXPECT_GT(obstacle, 50u) << name;
    }
    // Nothing of the obstacle lies upslope of its face, nothing of the snow starts downslope of it.
    const auto x_obst = s.flume->obstacle_x();
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (P.kind[i] == Kind::Obstacle) { EXPECT_GE(P.x[i].x, *x_obst - 1e-9) << name; }
      if (P.kind[i] == Kind::Fluid && x_obst) { EXPECT_LT(P.x[i].x, *x_obst) << name; }
    }
  }
}

TEST(KatoFlume, CheckWarnsWhenAGapIsNotResolved) {
  const SceneLoad b = parse_scene(scene_doc("kato-b-preview.json"));
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(b.warnings.size(), 1u);
  EXPECT_NE(b.warnings[0].find("not resolved"), std::string::npos);
  std::ifstream fa(std::string(SNOWSPH_SCENES) + "/kato-a-preview.json");
  EXPECT_TRUE(parse_scene(json::parse(fa)).warnings.empty());
}

TEST(KatoFlume, BadFlumeFieldsAreNamed) {
  json doc = scene_doc("kato-a-preview.json");
  doc["flume"]["slope_angle_deg"] = 95;
  doc["flume"]["obstacle"]["stake_rows"] = 2;  // not a stakes obstacle
  doc["domain"] = {{"min", {0, 0, 0}}, {"max", {1, 1, 1}}};
  const SceneLoad l = parse_scene(doc);
  ASSERT_FALSE(l.ok());
  std::set<std::string> ptrs;
  for (const auto& v : l.violations) ptrs.insert(v.pointer);
  EXPECT_TRUE(ptrs.count("/flume/slope_angle_deg"));
  EXPECT_TRUE(ptrs.count("/flume/obstacle/stake_rows"));
  EXPECT_TRUE(ptrs.count("/domain"));
}

// The release's jitter (flume.release.jitter, in dx): the same count and mass, every particle within the
// amplitude of its node, and a value past the limit named.
TEST(KatoFlume, JitteredReleaseKeepsItsSnowNearItsNodes) {
  const Scene plain = load_scene("kato-a-preview.json");
  const Scene jittered = load_scene("kato-a-preview.json", {{"flume", {{"release", {{"jitter", 0.1}, {"seed", 7}}}}}});
  ASSERT_EQ(jittered.geometry.blocks.size(), 1u);
  EXPECT_DOUBLE_EQ(jittered.geometry.blocks[0].jitter, 0.1);
  EXPECT_EQ(jittered.geometry.blocks[0].seed, 7u);
  const Particles a = build_particles(plain.solver, plain.geometry);
  const Particles b = build_particles(jittered.solver, jittered.geometry);
  ASSERT_EQ(a.size(), b.size());
  const double dx = plain.solver.dx;
  double largest = 0;
  std::size_t moved = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a.is_fluid(i)) {  // the walls are the lattice's: the same to the bit
      EXPECT_EQ(norm(a.x[i] - b.x[i]), 0.0);
      continue;
    }
    for (int k = 0; k < 3; ++k) largest = std::max(largest, std::abs(a.x[i][k] - b.x[i][k]));
    moved += norm(a.x[i] - b.x[i]) > 0;
  }
  EXPECT_LE(largest, 0.1 * dx);
  EXPECT_GT(largest, 0.09 * dx);
  EXPECT_EQ(moved, 4096u);

  json doc = scene_doc("kato-a-preview.json");
  doc["flume"]["release"]["jitter"] = 0.3;
  const SceneLoad l = parse_scene(doc);
  ASSERT_FALSE(l.ok());
  ASSERT_EQ(l.violations.size(), 1u);
  EXPECT_EQ(l.violations[0].pointer, "/flume/release/jitter");
  EXPECT_NE(l.violations[0].message.find("0.25"), std::string::npos) << l.violations[0].message;

  // The slope check takes the jitter in: a block 1 mm above the slope's top edge clears it as a lattice and
  // not with its particles up to 2 mm off their nodes (0.1 dx at 0.02 m).
  doc["flume"]["release"]["jitter"] = 0.0;
  doc["flume"]["release"]["height"] = 0.15 + 0.001;  // (the slope falls 0.15 m under the block's half width)
  EXPECT_TRUE(parse_scene(doc).ok());
  doc["flume"]["release"]["jitter"] = 0.1;
  const SceneLoad low = parse_scene(doc);
  ASSERT_FALSE(low.ok());
  EXPECT_EQ(low.violations[0].pointer, "/flume/release/height");
  EXPECT_NE(low.violations[0].message.find("less the jitter"), std::string::npos) << low.violations[0].message;
}

// The snow lands on the slope almost at once (its upslope bottom edge 1 cm above it: 0.16 m above the slope
// below the block's centre; lower, the block would start inside the slope, which the scene check refuses)
// and flows until 0.2 s, the same with and without
// skipping unreached boundary particles. dx = 0.04 m and a shorter, narrower flume keep it quick (snow at
// rest on the slope is the implicit solve's dearest case).
TEST(KatoFlume, BoundarySkippingDoesNotChangeResults) {
  const json patch = {{"end_time", 0.2}, {"resolution", {{"dx", 0.04}}}, {"output", {{"frame_interval", 0}}},
                      {"flume", {{"slope_length", 1.2}, {"runout_length", 0.6}, {"width", 0.6},
                                 {"release", {{"height", 0.16}}}}}};
  Scene with = load_scene("kato-a-preview.json", patch);
  json p2 = patch;
  p2["boundary"] = {{"skip_unreached", false}};
  Scene without = load_scene("kato-a-preview.json", p2);
  ASSERT_TRUE(with.solver.skip_unreached_boundary);
  ASSERT_FALSE(without.solver.skip_unreached_boundary);
  Simulation a(with.solver, build_particles(with.solver, with.geometry), 1);
  Simulation b(without.solver, build_particles(without.solver, without.geometry), 1);
  while (a.time() < 0.2) {
    ASSERT_TRUE(a.step());
    ASSERT_TRUE(b.step());
  }
  ASSERT_EQ(a.steps(), b.steps());
  ASSERT_EQ(a.particles().size(), b.particles().size());
  double dmax = 0;
  std::size_t differ = 0;  // particles whose position, velocity or density differ in any bit
  for (std::size_t i = 0; i < a.particles().size(); ++i) {
    ASSERT_EQ(a.particles().id[i], b.particles().id[i]);
    dmax = std::max(dmax, norm(a.particles().x[i] - b.particles().x[i]));
    const auto& pa = a.particles();
    const auto& pb = b.particles();
    differ += !(pa.x[i].x == pb.x[i].x && pa.x[i].y == pb.x[i].y && pa.x[i].z == pb.x[i].z && pa.v[i].x == pb.v[i].x &&
                pa.v[i].y == pb.v[i].y && pa.v[i].z == pb.v[i].z && pa.rho[i] == pb.rho[i]);
  }
  std::printf("boundary skipping: max position difference %.3g m after %.3f s; active boundary mean %.0f of %zu\n",
              dmax, a.time(), static_cast<double>(a.active_boundary_sum()) / a.steps(),
              a.particles().size() - a.fluid_count());
  EXPECT_EQ(differ, 0u) << "boundary skipping changed the results (scene-format.md: the same to the last bit)";
  EXPECT_GT(a.active_boundary_max(), 0u);  // the snow did reach the flume
  const double boundary = static_cast<double>(a.particles().size() - a.fluid_count());
  EXPECT_LT(static_cast<double>(a.active_boundary_sum()) / a.steps(), 0.5 * boundary);  // most was skipped
  EXPECT_EQ(b.active_boundary_max(), b.particles().size() - b.fluid_count());
}

// The implicit Bingham solve's sums are taken by fixed blocks of rows (implicit_viscosity.cpp), so a whole
// run of snow on the flume repeats to the last bit on 1, 2 and 3 threads, as the rate pass always did (the
// reduced flume of the test above, to 0.1 s).
TEST(KatoFlume, ImplicitRunGivesTheSameBitsOnAnyThreadCount) {
  const json patch = {{"end_time", 0.1}, {"resolution", {{"dx", 0.04}}}, {"output", {{"frame_interval", 0}}},
                      {"flume", {{"slope_length", 1.2}, {"runout_length", 0.6}, {"width", 0.6},
                                 {"release", {{"height", 0.16}}}}}};
  const Scene s = load_scene("kato-a-preview.json", patch);
  ASSERT_EQ(s.solver.material.treatment, ViscosityTreatment::Implicit);
  Simulation one(s.solver, build_particles(s.solver, s.geometry), 1);
  Simulation two(s.solver, build_particles(s.solver, s.geometry), 2);
  Simulation three(s.solver, build_particles(s.solver, s.geometry), 3);
  ASSERT_GT(one.fluid_count(), 2u * 128u);  // more than one summation block
  while (one.time() < 0.1) {
    ASSERT_TRUE(one.step());
    ASSERT_TRUE(two.step());
    ASSERT_TRUE(three.step());
  }
  ASSERT_GT(one.viscous_solve_stats().iterations, 0);
  for (const Simulation* other : {&two, &three}) {
    ASSERT_EQ(one.time(), other->time());
    ASSERT_EQ(one.viscous_solve_stats().iterations, other->viscous_solve_stats().iterations);
    for (std::size_t i = 0; i < one.particles().size(); ++i) {
      ASSERT_EQ(one.particles().id[i], other->particles().id[i]);
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(one.particles().x[i][c], other->particles().x[i][c]) << "particle " << i;
        ASSERT_EQ(one.particles().v[i][c], other->particles().v[i][c]) << "particle " << i;
      }
    }
  }
}

// Snow that falls off the flume leaves at the next neighbour-list build that starts a step, at most 25 steps
// (kLossWait in simulation.cpp) after the loss rule first finds it lost; the mass stays in balance at every
// step. A short flume as wide as the release: the snow spills over the sides and off the far end.
// Before session 22 each step that found a particle lost forced a list build of its own.
TEST(KatoFlume, LostSnowLeavesWithinTheWaitAndTheMassBalances) {
  const double end = 0.7;
  const json patch = {{"end_time", end}, {"resolution", {{"dx", 0.04}}}, {"output", {{"frame_interval", 0}}},
                      {"flume", {{"slope_length", 0.6}, {"runout_length", 0.2}, {"width", 0.4},
                                 {"release", {{"size", {0.2, 0.4, 0.2}}, {"height", 0.16}}}}}};
  const Scene s = load_scene("kato-a-preview.json", patch);
  ASSERT_TRUE(s.solver.loss.enabled);
  Simulation sim(s.solver, build_particles(s.solver, s.geometry), 2);
  const double m0 = sim.total_mass();
  std::map<std::uint32_t, std::int64_t> lost_at;  // id -> the step at whose end the rule first found it lost
  std::size_t left = 0;
  int waited_max = 0;
  while (sim.time() < end) {
    ASSERT_TRUE(sim.step());
    const Particles& P = sim.particles();
    std::set<std::uint32_t> present;
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (!P.is_fluid(i)) continue;
      present.insert(P.id[i]);
      if (s.solver.loss.lost(P.x[i])) lost_at.emplace(P.id[i], sim.steps());
    }
    for (auto it = lost_at.begin(); it != lost_at.end();) {
      const auto waited = static_cast<int>(sim.steps() - it->second);
      waited_max = std::max(waited_max, waited);
      if (!present.count(it->first)) { ++left; it = lost_at.erase(it); continue; }
      // Found lost after step k, it leaves in step k + 1 + kLossWait at the latest (at that step's start).
      ASSERT_LE(waited, 25) << "particle " << it->first << " still there " << waited << " steps after it was lost";
      ++it;
    }
    ASSERT_EQ(sim.lost_count(), left);  // nothing leaves that was not found lost
    ASSERT_NEAR(sim.total_mass() + sim.lost_mass(), m0, 1e-12 * m0);
  }
  std::printf("lost over the edge: %zu of %zu particles, the longest wait %d steps, %lld list builds in %lld steps\n",
              left, left + sim.fluid_count(), waited_max, static_cast<long long>(sim.neighbor_list_builds()),
              static_cast<long long>(sim.steps()));
  EXPECT_GT(left, 50u);  // the sides fell off
  EXPECT_GT(sim.fluid_count(), 0u);  // the middle landed on the slope
}

// A run cut short while the release is still falling: nothing has stopped (the snow never got going), the
// largest s is the release's (upslope of the top edge: negative), and the mass balance still closes.
TEST(KatoFlume, ARunCutShortInTheFreeFallHasNotStopped) {
  const Scene s = load_scene("kato-a-preview.json", {{"end_time", 0.004}, {"output", {{"interval", 0.002}, {"frame_interval", 0}}},
                                                     {"resolution", {{"dx", 0.04}}}});
  const RunResult res = run_scene(s, RunOptions{});
  ASSERT_EQ(res.status, RunStatus::Completed);
  ASSERT_TRUE(res.avalanche);
  const AvalancheResult& a = *res.avalanche;
  EXPECT_FALSE(a.stop_time_s.has_value()) << *a.stop_time_s;  // (read 0 before)
  EXPECT_LT(a.final_speed_percentile_m_s, a.stop_speed_m_s);  // slower than the threshold, yet not stopped
  ASSERT_FALSE(a.front_max_s_m.empty());
  EXPECT_LT(a.front_max_s_m.front(), 0.0);  // (held at dx/2 before)
  EXPECT_NEAR(a.on_flume_kg + a.off_flume_kg + a.lost_kg, a.total_kg, 1e-12 * a.total_kg);
}

double column(const NamedValues& row, const std::string& name) {
  for (const auto& [k, v] : row)
    if (k == name) return v;
  throw std::runtime_error("no column " + name);
}

// The avalanche metrics on a state made by hand (no step taken), so each figure has an answer worked out
// here: 100 particles in a row along the run-out floor at known s, one more in the air past the flume's end.
// The front is the 99th percentile of s plus dx/2 and front_max the largest plus dx/2; the deposit holds the
// snow's volume (sum of thickness x cell^2 / cos slope over the cells = sum of m / rho); the particle off
// the flume counts apart; and a state with no snow on the flume gives no front speed.
TEST(KatoFlume, MetricsOfAStateMadeByHand) {
  Scene s = load_scene("kato-a-preview.json");
  ASSERT_TRUE(s.flume);
  const Flume& f = *s.flume;
  const FlumeProfile& prof = f.profile;
  const double dx = s.solver.dx, m = s.solver.particle_mass(), rho = s.solver.rho0;
  const double s0 = prof.s_fillet_end() + 0.2;  // on the floor, past the fillet
  Particles P;
  for (int k = 0; k < 100; ++k) {
    const Vec3 q = prof.point(s0 + 0.01 * k);
    P.add(Vec3{q.x, 0.0, q.z + 0.5 * dx}, Vec3{}, rho, m, Kind::Fluid);
  }
  P.add(Vec3{prof.end_x() + 0.3, 0.0, 0.2}, Vec3{}, rho, m, Kind::Fluid);  // in the air past the end
  P.add(Vec3{prof.point(s0).x, 0.0, prof.point(s0).z - 0.5 * dx}, Vec3{}, rho, m, Kind::Wall);
  Simulation sim(s.solver, P, 1);
  AvalancheMonitor mon(f, s.solver);
  const NamedValues row = mon.sample(sim);
  // Nearest rank: the 99th percentile of 100 values is the 99th smallest.
  const double front = column(row, "front_s_m"), fmax = column(row, "front_max_s_m");
  EXPECT_NEAR(front, s0 + 0.01 * 98 + 0.5 * dx, 1e-9);
  EXPECT_NEAR(fmax, s0 + 0.01 * 99 + 0.5 * dx, 1e-9);
  EXPECT_EQ(column(row, "front_speed_m_s"), 0.0);  // (one sample)
  const AvalancheResult a = mon.finish(sim, 101 * m, 1);
  EXPECT_NEAR(a.on_flume_kg, 100 * m, 1e-12);
  EXPECT_NEAR(a.off_flume_kg, m, 1e-12);
  EXPECT_NEAR(a.runout_m, front, 1e-12);
  double volume = 0;  // the deposit grid's snow volume, from its thickness
  for (int j = 0; j < a.deposit.ny; ++j)
    for (int i = 0; i < a.deposit.nx; ++i)
      volume += a.deposit.at(i, j) * a.deposit.cell * a.deposit.cell / prof.cos_slope(a.deposit.centre(i, j).first);
  EXPECT_NEAR(volume, 100 * m / rho, 1e-9 * volume);
  EXPECT_FALSE(a.stop_time_s.has_value());  // never moved
}


// Kato A preview (dx = 0.02 m) from release to the scene's end time (4 s), every output written (frames once
// a second, to keep the files small). About five minutes on one thread of this machine.
TEST(KatoFlume, CaseARunsToTheEndWithConsistentMetricsAndOutputs) {
  const json patch = {{"output", {{"frame_interval", 1.0}}}};
  const Scene s = load_scene("kato-a-preview.json", patch);
  const auto dir = std::filesystem::temp_directory_path() / "snowsph_test_kato_a";
  std::filesystem::remove_all(dir);
  RunOptions opt;
  opt.out_dir = dir;
  opt.threads = 1;  // small: a second thread buys little, and ctest runs two tests at once
  opt.scene_json = patch.dump();
  const RunResult r = run_scene(s, opt);
  ASSERT_EQ(r.status, RunStatus::Completed) << (r.diagnostic ? r.diagnostic->message() : "");
  ASSERT_TRUE(r.avalanche);
  const AvalancheResult& a = *r.avalanche;
  const json sum = run_summary(s, r, 2);
  // No NaN or infinity anywhere in the summary (nlohmann would write them as null).
  std::function<void(const json&, const std::string&)> finite = [&](const json& j, const std::string& where) {
    if (j.is_number_float()) { EXPECT_TRUE(std::isfinite(j.get<double>())) << where; }
    if (j.is_object()) for (const auto& [k, v] : j.items()) finite(v, where + "/" + k);
    if (j.is_array()) for (const auto& v : j) finite(v, where);
  };
  finite(sum, "");
  const double dx = s.solver.dx;

  // Mass: every particle is on the flume or counted lost, and their masses add up to the release.
  const std::size_t per_side = static_cast<std::size_t>(std::lround(0.3 / dx)) + (s.flume->release_nodes ? 1 : 0);
  EXPECT_EQ(r.fluid_particles, per_side * per_side * per_side);
  EXPECT_NEAR(a.on_flume_kg + a.off_flume_kg + a.lost_kg, a.total_kg, 1e-12 * a.total_kg);
  EXPECT_NEAR(a.total_kg, r.initial_mass, 1e-12 * a.total_kg);
  EXPECT_LT(a.lost_kg, 0.5 * a.total_kg);

  // The front advances monotonically (within half a spacing) while nothing has left the flume, and it
  // reaches the run-out.
  double last = -1e9;
  for (const auto& row : r.series) {
    if (column(row, "lost_kg") > 0) break;
    const double f = column(row, "front_s_m");
    EXPECT_GE(f, last - 0.5 * dx) << "t = " << column(row, "t_s");
    last = std::max(last, f);
  }
  EXPECT_GT(a.runout_m, s.flume->profile.foot_s());
  EXPECT_GT(a.max_front_speed_m_s, 1.0);
  // The stop criterion's speed at the end is the last series row's, and a stop time is given exactly when it
  // is below the threshold (so a run that did not stop says how fast it still was).
  EXPECT_EQ(a.final_speed_percentile_m_s, column(r.series.back(), "speed_p95_m_s"));
  EXPECT_EQ(a.stop_time_s.has_value(), a.final_speed_percentile_m_s < a.stop_speed_m_s);
  EXPECT_EQ(sum["avalanche"]["stop"]["final_speed_m_s"].get<double>(), a.final_speed_percentile_m_s);
  EXPECT_EQ(sum["avalanche"]["stop"]["threshold_m_s"].get<double>(), s.flume->metrics.stop_speed);
  // The deposit lies on the run-out and the lower slope (within 1.5 m of the foot), inside the flume.
  ASSERT_TRUE(a.bounds_m);
  const FlumeProfile& prof = s.flume->profile;
  EXPECT_GT((*a.bounds_m)[0], prof.point(prof.foot_s() - 1.5).x);
  // The footprint's box is made of whole deposit cells, so its far edge may pass the flume's end by less than
  // one cell (the cell that holds the last snow).
  EXPECT_LT((*a.bounds_m)[2], prof.end_x() + a.deposit.cell);
  EXPECT_GT(a.area_m2, 0.05);
  EXPECT_GT(a.volume_m3, 0.5 * 0.027);
  EXPECT_GT(a.max_at_m[0], prof.point(prof.foot_s() - 1.5).x);
  std::printf("Kato A, dx = %.2f m, %.1f s: runout %.3f m (%.3f m past the corner), max front speed %.2f m/s, "
              "stop %s, deposit area %.3f m^2, volume %.4f m^3, lost %.1f %%, %lld steps in %.0f s wall\n",
              dx, r.sim_time, a.runout_m, a.runout_from_foot_m, a.max_front_speed_m_s,
              a.stop_time_s ? std::to_string(*a.stop_time_s).c_str() : "none", a.area_m2, a.volume_m3,
              100 * a.lost_kg / a.total_kg, static_cast<long long>(r.steps), r.wall_seconds);

  // deposit.asc: header and one value per cell.
  {
    std::ifstream f(dir / "deposit.asc");
    std::string key;
    double v;
    int ncols = 0, nrows = 0;
    for (int k = 0; k < 6; ++k) {
      f >> key >> v;
      if (key == "ncols") ncols = static_cast<int>(v);
      if (key == "nrows") nrows = static_cast<int>(v);
    }
    EXPECT_EQ(ncols, a.deposit.nx);
    EXPECT_EQ(nrows, a.deposit.ny);
    std::size_t n = 0;
    while (f >> v) ++n;
    EXPECT_EQ(n, static_cast<std::size_t>(ncols) * nrows);
    EXPECT_TRUE(std::filesystem::exists(dir / "peak_velocity.asc"));
  }
  // deposit.geojson: a FeatureCollection with a MultiPolygon of closed rings (RFC 7946).
  {
    std::ifstream f(dir / "deposit.geojson");
    const json g = json::parse(f);
    EXPECT_EQ(g["type"], "FeatureCollection");
    const json& geom = g["features"][0]["geometry"];
    ASSERT_EQ(geom["type"], "MultiPolygon");
    ASSERT_FALSE(geom["coordinates"].empty());
    for (const auto& poly : geom["coordinates"])
      for (const auto& ring : poly) {
        ASSERT_GE(ring.size(), 4u);
        EXPECT_EQ(ring.front(), ring.back());
      }
    EXPECT_NEAR(g["features"][0]["properties"]["area_m2"].get<double>(), a.area_m2, 1e-9);
  }
  // snapshots.h5 holds every frame the .pvd lists; front.csv one row per sample.
  EXPECT_EQ(count_snapshot_frames(dir / "snapshots.h5"), r.frames.size());
  {
    std::ifstream f(dir / "front.csv");
    std::size_t lines = 0;
    for (std::string l; std::getline(f, l);) ++lines;
    EXPECT_EQ(lines, a.t_s.size() + 1);
  }
  std::filesystem::remove_all(dir);
}

// The snow upslope of the obstacle on a state made by hand: 30 of 100 particles upslope of the obstacle's
// face (one of them in the air above the slope: all snow still simulated counts), 70 downslope of it, on
// or past the flume; the fraction is 0.3 exactly, and the face's s is the profile's s at its plan x. Case A
// has no obstacle and so no such metric.
TEST(KatoFlume, SnowUpslopeOfTheObstacleOnAStateMadeByHand) {
  for (const char* name : {"kato-a-preview.json", "kato-d-preview.json"}) {
    Scene s = load_scene(name);
    ASSERT_TRUE(s.flume);
    const Flume& f = *s.flume;
    const FlumeProfile& prof = f.profile;
    const double dx = s.solver.dx, m = s.solver.particle_mass(), rho = s.solver.rho0;
    const auto xo = f.obstacle_x();
    const double s_face = xo ? prof.project(*xo, 0.0).s : prof.foot_s() + 0.5;
    Particles P;
    for (int k = 0; k < 30; ++k) {  // upslope of the face, 1 cm apart, the last 5 mm from it
      const Vec3 q = prof.point(s_face - 0.005 - 0.01 * k);
      P.add(Vec3{q.x, 0.0, q.z + (k == 0 ? 0.4 : 0.5 * dx)}, Vec3{}, rho, m, Kind::Fluid);
    }
    for (int k = 0; k < 70; ++k) {  // downslope of it
      const Vec3 q = prof.point(s_face + 0.005 + 0.01 * k);
      P.add(Vec3{q.x, 0.0, q.z + 0.5 * dx}, Vec3{}, rho, m, Kind::Fluid);
    }
    P.add(Vec3{prof.point(s_face).x, 0.0, prof.point(s_face).z - 0.5 * dx}, Vec3{}, rho, m, Kind::Wall);
    Simulation sim(s.solver, P, 1);
    AvalancheMonitor mon(f, s.solver);
    mon.sample(sim);
    const AvalancheResult a = mon.finish(sim, 100 * m, 1);
    if (!xo) {
      EXPECT_FALSE(a.upslope_of_obstacle_fraction) << name;
      EXPECT_FALSE(a.obstacle_s_m) << name;
      continue;
    }
    ASSERT_TRUE(a.upslope_of_obstacle_fraction);
    EXPECT_NEAR(*a.upslope_of_obstacle_fraction, 0.3, 1e-12);
    ASSERT_TRUE(a.obstacle_s_m);
    EXPECT_NEAR(*a.obstacle_s_m, s_face, 1e-12);
    EXPECT_GT(*a.obstacle_s_m, prof.foot_s());  // the notched wall stands on the run-out
  }
}

// A whole run of a scene with an obstacle reports the metric (at 0.02 s all the snow is still upslope).
TEST(KatoFlume, ObstacleCaseMeasuresSnowUpslopeOfIt) {
  const json patch = {{"end_time", 0.02}, {"resolution", {{"dx", 0.03}}}, {"output", {{"frame_interval", 0}}}};
  for (const char* name : {"kato-a-preview.json", "kato-d-preview.json"}) {
    const Scene s = load_scene(name, patch);
    RunOptions opt;
    opt.threads = 1;
    const RunResult r = run_scene(s, opt);
    ASSERT_EQ(r.status, RunStatus::Completed);
    ASSERT_TRUE(r.avalanche);
    if (std::string(name) == "kato-a-preview.json") {
      EXPECT_FALSE(r.avalanche->upslope_of_obstacle_fraction);
      EXPECT_FALSE(r.avalanche->obstacle_s_m);
    } else {
      ASSERT_TRUE(r.avalanche->upslope_of_obstacle_fraction);
      EXPECT_GT(*r.avalanche->upslope_of_obstacle_fraction, 0.99);  // all of it, at the start
      EXPECT_GT(*r.avalanche->obstacle_s_m, s.flume->profile.foot_s());
    }
  }
}

}  // namespace
}  // namespace snowsph
