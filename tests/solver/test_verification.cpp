// The shared error norms and analytic solutions (verification.hpp) and the observed order / Richardson
// estimate (convergence.hpp) on inputs whose answers are known; the per-job error estimate (error_estimate.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <tuple>

#include "scene_fixture.hpp"

#include "snowsph/convergence.hpp"
#include "snowsph/error_estimate.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/scene_json.hpp"
#include "snowsph/verification.hpp"

using namespace snowsph;

TEST(Convergence, OrderFromErrorsAgainstAReference) {
  // e = C h^2 on a halving ladder: p = 2 exactly; on a sqrt(2) ladder too.
  const auto p = observed_order(3.0 * 0.04 * 0.04, 3.0 * 0.02 * 0.02, 0.04, 0.02);
  ASSERT_TRUE(p.p);
  EXPECT_NEAR(*p.p, 2.0, 1e-12);
  const double h1 = 0.04, h2 = 0.04 / std::sqrt(2.0);
  EXPECT_NEAR(*observed_order(std::pow(h1, 1.3), std::pow(h2, 1.3), h1, h2).p, 1.3, 1e-12);
  // A finer run further off gives a negative order, reported as such.
  EXPECT_LT(*observed_order(0.1, 0.2, 0.04, 0.02).p, 0);
  EXPECT_FALSE(observed_order(0.0, 0.1, 0.04, 0.02).p);
  EXPECT_FALSE(observed_order(0.1, 0.1, 0.02, 0.02).p);
}

TEST(Convergence, SelfConvergenceOrderAndRichardson) {
  // r(h) = r0 + C h^p with unequal ratios (0.04, 0.028, 0.02): the order and the limit are recovered.
  const double r0 = 4.2, C = -3.0, p = 1.5;
  auto r = [&](double h) { return r0 + C * std::pow(h, p); };
  const auto est = observed_order_three(0.04, 0.028, 0.02, r(0.04), r(0.028), r(0.02));
  ASSERT_TRUE(est.p) << est.reason;
  EXPECT_NEAR(*est.p, p, 1e-9);
  const auto rinf = richardson(r(0.028), r(0.02), 0.028, 0.02, *est.p);
  ASSERT_TRUE(rinf);
  EXPECT_NEAR(*rinf, r0, 1e-9);
  // Constant ratio: the closed form log(|r1-r2|/|r2-r3|)/log(q).
  const auto c = observed_order_three(0.04, 0.02, 0.01, 1.0, 1.3, 1.4);
  EXPECT_NEAR(*c.p, std::log(0.3 / 0.1) / std::log(2.0), 1e-9);
  // Non-monotone: no order, and a reason.
  const auto nm = observed_order_three(0.04, 0.02, 0.01, 1.0, 1.3, 1.2);
  EXPECT_FALSE(nm.p);
  EXPECT_NE(nm.reason.find("monotone"), std::string::npos);
  EXPECT_FALSE(observed_order_three(0.04, 0.02, 0.01, 1.0, 1.0, 1.2).p);
  EXPECT_FALSE(richardson(1.0, 1.1, 0.04, 0.02, -1.0));
  // An order near 0 gives no Richardson run-out: 7.000, 7.500, 7.999 m gave p = 0.003 and 257 m.
  const auto slow = observed_order_three(0.08, 0.04, 0.02, 7.0, 7.5, 7.999);
  ASSERT_TRUE(slow.p);
  EXPECT_LT(*slow.p, 0.01);
  EXPECT_FALSE(richardson(7.5, 7.999, 0.04, 0.02, *slow.p));
  EXPECT_TRUE(richardson(7.5, 7.999, 0.04, 0.02, kMinRichardsonOrder));
}

TEST(Verification, AnalyticSolutions) {
  // Morris et al. (1997): zero at t = 0, the parabola F y (L - y) / (2 nu) at late times (peak 1.25e-5 m/s).
  const double L = 1e-3, nu = 1e-6, F = 1e-4;
  EXPECT_EQ(morris_poiseuille_u(0.5e-3, 0.0, L, nu, F), 0.0);  // exactly (the series alone left 2.5e-12)
  EXPECT_NEAR(morris_poiseuille_u(0.5e-3, 10.0, L, nu, F), 1.25e-5, 1e-12);
  EXPECT_NEAR(morris_poiseuille_u(0.0, 0.1, L, nu, F), 0.0, 1e-15);
  // Bingham, GPUSPH set: plug |y| <= 0.25 m at 0.015625 m/s, zero at the wall, continuous at the plug edge.
  const double G = 0.05, ty = 0.0125, mu = 0.1, H = 0.5;
  EXPECT_NEAR(bingham_poiseuille_u(0.0, G, ty, mu, H), 0.015625, 1e-12);
  EXPECT_NEAR(bingham_poiseuille_u(0.5, G, ty, mu, H), 0.0, 1e-12);
  EXPECT_NEAR(bingham_poiseuille_u(0.25 + 1e-9, G, ty, mu, H), 0.015625, 1e-9);
  EXPECT_NEAR(bingham_poiseuille_u(0.0, G, 0.0, mu, H), G * H * H / (2 * mu), 1e-12);  // Newtonian limit
  // Driven the other way (gravity along -x): the mirror image, plug included (it gave -0.125 m/s).
  for (double y : {0.0, 0.1, 0.25 + 1e-9, 0.3, 0.45, 0.5})
    EXPECT_NEAR(bingham_poiseuille_u(y, -G, ty, mu, H), -bingham_poiseuille_u(y, G, ty, mu, H), 1e-15) << y;
}

TEST(Verification, Norms) {
  // Exact hydrostatic pressures give 0; 1 % high everywhere gives 0.01; the top layer is excluded.
  std::vector<Vec3> x;
  std::vector<double> p, p1;
  for (int k = 0; k < 10; ++k) {
    x.push_back({0, 0.05 * k + 0.025, 0});
    const double depth = 0.5 - x.back().y;
    p.push_back(1000 * 9.81 * depth);
    p1.push_back(1.01 * 1000 * 9.81 * depth);
  }
  p.back() = 1e6;  // the top particle (depth 0.025 m < 0.04 m): not counted
  p1.back() = 1e6;
  EXPECT_NEAR(*hydrostatic_pressure_error(x, p, 1, 0.5, 1000, 9.81, 0.04), 0.0, 1e-12);
  EXPECT_NEAR(*hydrostatic_pressure_error(x, p1, 1, 0.5, 1000, 9.81, 0.04), 0.01, 1e-12);
  EXPECT_FALSE(relative_l2({1.0}, {0.0}));
  // Front RMS: a series equal to the table gives 0; one offset by 0.1 gives 0.1; a short series none.
  const Table ref{{1.0, 1.5}, {2.0, 2.0}};
  const std::vector<double> t{0.0, 0.5, 1.0, 1.5}, Z{1.0, 1.5, 2.0, 2.5}, Z1{1.1, 1.6, 2.1, 2.6};
  EXPECT_NEAR(*front_rms_error(t, Z, ref, 2.0).value, 0.0, 1e-12);   // T = 2 t
  EXPECT_NEAR(*front_rms_error(t, Z1, ref, 2.0).value, 0.1, 1e-12);
  EXPECT_FALSE(front_rms_error({0.0, 0.6}, {1.0, 1.6}, ref, 2.0).value);
  EXPECT_NEAR(*series_rms_difference(t, Z1, t, Z), 0.1, 1e-12);
}

TEST(Verification, MartinMoyceTableReads) {
  const Table t = read_reference_table(std::string(SNOWSPH_TEST_DATA) + "/martin-moyce-1952-front.csv");
  ASSERT_EQ(t.size(), 15u);
  EXPECT_GT(t.front().first, 0.4);
  EXPECT_LT(t.back().first, 3.4);
}

// The Kato preview on a small flume (a 1.2-m slope, the given run-out floor, 0.8 m wide) with a 0.24-m
// release at dx = 0.04 m, to 0.8 s, with the error estimate: seconds for all three levels.
static nlohmann::json small_flume(double runout_length_m) {
  nlohmann::json doc = test::scene_doc("kato-a-preview.json");
  doc.merge_patch({{"end_time", 0.8}, {"resolution", {{"dx", 0.04}}}, {"error_estimate", true},
                   {"output", {{"interval", 0.02}, {"frame_interval", 0}}},
                   {"flume", {{"slope_length", 1.2}, {"runout_length", runout_length_m}, {"width", 0.8},
                              {"release", {{"size", {0.24, 0.24, 0.24}}, {"height", 0.3}}}}}});
  return doc;
}

// The per-job error estimate on a small flume (seconds): three levels dx, 2 dx, 4 dx, their run-outs and
// differences, the cost, and the order/Richardson pair either both given or both null with a reason.
TEST(ErrorEstimate, SmallFlumeThreeLevels) {
  const SceneLoad load = parse_scene(small_flume(0.8));
  ASSERT_TRUE(load.ok()) << format_violations(load.violations);
  EXPECT_TRUE(load.scene->run.error_estimate);
  EXPECT_EQ(load.normalised["error_estimate"], true);
  RunOptions opt;
  const RunResult fine = run_scene(*load.scene, opt);
  ASSERT_EQ(fine.status, RunStatus::Completed);
  const nlohmann::json e = run_error_estimate(load.normalised, *load.scene, fine, opt);
  std::printf("error estimate: %s\n", e.dump().c_str());
  ASSERT_EQ(e["levels"].size(), 3u);
  // The 0.24-m cube on the nodes at 0.04 m: 7 particles a side over 0.28 m; the coarse levels re-cut it to
  // 4 and 2 a side over the same 0.28 m (coarse_level), at 0.07 and 0.14 m.
  EXPECT_DOUBLE_EQ(e["levels"][0]["dx_m"].get<double>(), 0.04);
  EXPECT_NEAR(e["levels"][1]["dx_m"].get<double>(), 0.07, 1e-15);
  EXPECT_NEAR(e["levels"][2]["dx_m"].get<double>(), 0.14, 1e-15);
  EXPECT_EQ(e["levels"][0]["fluid_particles"], 343);
  EXPECT_EQ(e["levels"][1]["fluid_particles"], 64);
  EXPECT_EQ(e["runout_m"].get<double>(), fine.avalanche->runout_m);
  EXPECT_EQ(e["levels"][1]["status"], "completed") << e["levels"][1]["message"];
  ASSERT_TRUE(e["runout_2dx_m"].is_number());
  EXPECT_NEAR(e["runout_difference_m"].get<double>(), e["runout_m"].get<double>() - e["runout_2dx_m"].get<double>(), 1e-12);
  // A coarse level has fewer particles and costs less than the run itself.
  EXPECT_LT(e["levels"][1]["fluid_particles"].get<double>(), 0.2 * fine.fluid_particles);
  EXPECT_GT(e["extra_wall_seconds"].get<double>(), 0);
  EXPECT_EQ(e["observed_order"].is_number() && e["observed_order"].get<double>() >= kMinRichardsonOrder,
            e["richardson_runout_m"].is_number());
  if (!e["observed_order"].is_number()) {
    EXPECT_FALSE(e["order_note"].get<std::string>().empty());
  } else {  // the order is the three run-outs' own
    const auto o = observed_order_three(0.14, 0.07, 0.04, e["runout_4dx_m"].get<double>(), e["runout_2dx_m"].get<double>(),
                                        e["runout_m"].get<double>());
    ASSERT_TRUE(o.p);
    EXPECT_DOUBLE_EQ(e["observed_order"].get<double>(), *o.p);
  }
  // Every level releases the same snow (the scene at 0.08 and 0.16 m as written would release 4 and 3
  // particles a side over 0.32 and 0.48 m: 1.5 and 5 times the mass), and no note says otherwise.
  for (const auto& l : e["levels"])
    EXPECT_NEAR(l["fluid_mass_kg"].get<double>(), fine.initial_mass, 1e-9 * fine.initial_mass) << l.dump();
  EXPECT_LT(e["release_mass_spread"].get<double>(), 1e-9);
  EXPECT_EQ(e["order_note"].get<std::string>().find("different snow masses"), std::string::npos) << e["order_note"];
  for (const auto& l : e["levels"]) EXPECT_FALSE(l["runout_at_flume_end"].get<bool>()) << l.dump();  // (a 2-m flume)
  EXPECT_EQ(e.dump().find("NaN"), std::string::npos);
}

// The coarse levels of the paper scene (31 particles a side on the nodes at 0.01 m): 16 and 8 a side at the
// spacings that fill the same 0.31 m, the same snow, centred where the fine release is; and of the preview
// (16 a side at 0.02 m): 2 dx and 4 dx exactly. A cells lattice (30 a side at 0.01 m) re-cuts to 15 and 8.
TEST(ErrorEstimate, CoarseLevelsReleaseTheSameSnowWhereTheFineOneIs) {
  struct Case { const char* scene; const char* lattice; long long n, n2, n4; double dx, dx2, dx4; };
  for (const Case& k : {Case{"kato-a.json", "nodes", 31, 16, 8, 0.01, 0.31 / 16, 0.31 / 8},
                        Case{"kato-a-preview.json", "nodes", 16, 8, 4, 0.02, 0.04, 0.08},
                        Case{"kato-a.json", "cells", 30, 15, 8, 0.01, 0.02, 0.0375}}) {
    nlohmann::json doc = test::scene_doc(k.scene);
    doc["flume"]["release"]["lattice"] = k.lattice;
    const SceneLoad fine = parse_scene(doc);
    ASSERT_TRUE(fine.ok()) << format_violations(fine.violations);
    const double n3 = static_cast<double>(k.n * k.n * k.n);
    EXPECT_EQ(count_particles(fine.scene->solver, fine.scene->geometry).fluid, k.n * k.n * k.n) << k.scene;
    // The centre of the region the fine lattice fills (each particle with its cell).
    FluidBlock rb;
    const auto box = fine.scene->flume->release_box();
    rb.box = {box[0], box[1]};
    rb.nodes = fine.scene->flume->release_nodes;
    const LatticeFill fill = lattice_fill(rb, k.dx, 3);
    const double span = static_cast<double>(k.n) * k.dx;
    const Vec3 centre{fill.lo.x + 0.5 * span, fill.lo.y + 0.5 * span, fill.lo.z + 0.5 * span};
    for (const auto& [factor, n_c, dx_c] : {std::tuple{2.0, k.n2, k.dx2}, std::tuple{4.0, k.n4, k.dx4}}) {
      const CoarseLevel c = coarse_level(fine.normalised, *fine.scene, factor);
      EXPECT_NEAR(c.dx_m, dx_c, 1e-15) << k.scene << " " << factor;
      EXPECT_EQ(c.scene["error_estimate"], false);
      const SceneLoad coarse = parse_scene(c.scene);
      ASSERT_TRUE(coarse.ok()) << format_violations(coarse.violations);
      EXPECT_DOUBLE_EQ(coarse.scene->solver.dx, c.dx_m);
      const Particles P = build_particles(coarse.scene->solver, coarse.scene->geometry);
      double mass = 0;
      Vec3 sum{};
      std::size_t n = 0;
      for (std::size_t i = 0; i < P.size(); ++i) {
        if (!P.is_fluid(i)) continue;
        mass += P.mass[i];
        sum += P.mass[i] * P.x[i];
        ++n;
      }
      EXPECT_EQ(n, static_cast<std::size_t>(n_c * n_c * n_c)) << k.scene << " " << factor;
      const double fine_mass = n3 * fine.scene->solver.particle_mass();
      // The same snow to the rounding of the spacing (exactly here: n_c dx_c = n dx on every axis, or, for the
      // cells lattice at 4 dx, 8 x 0.0375 = 0.30 m).
      EXPECT_NEAR(mass, fine_mass, 1e-9 * fine_mass) << k.scene << " " << factor;
      const Vec3 com = (1.0 / mass) * sum;
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(com[a], centre[a], 1e-9) << k.scene << " " << factor << " axis " << a;
    }
  }
  // A jittered release is jittered at the coarse levels too, by the same fraction of their spacing and seed.
  nlohmann::json doc = test::scene_doc("kato-a-preview.json");
  doc["flume"]["release"]["jitter"] = 0.1;
  doc["flume"]["release"]["seed"] = 5;
  const SceneLoad fine = parse_scene(doc);
  ASSERT_TRUE(fine.ok()) << format_violations(fine.violations);
  const SceneLoad coarse = parse_scene(coarse_level(fine.normalised, *fine.scene, 2.0).scene);
  ASSERT_TRUE(coarse.ok()) << format_violations(coarse.violations);
  EXPECT_DOUBLE_EQ(coarse.scene->geometry.blocks.at(0).jitter, 0.1);
  EXPECT_EQ(coarse.scene->geometry.blocks.at(0).seed, 5u);
}

// A level whose front is at the flume's end is flagged, and no order is made of it: the small flume of
// SmallFlumeThreeLevels with its run-out floor cut to 0.1 m, so that the snow reaches the end by 0.8 s.
TEST(ErrorEstimate, AFrontAtTheFlumesEndIsNoRunOut) {
  const SceneLoad load = parse_scene(small_flume(0.1));
  ASSERT_TRUE(load.ok()) << format_violations(load.violations);
  RunOptions opt;
  const RunResult fine = run_scene(*load.scene, opt);
  ASSERT_EQ(fine.status, RunStatus::Completed);
  const nlohmann::json e = run_error_estimate(load.normalised, *load.scene, fine, opt);
  const double end_s = load.scene->flume->profile.length();
  int at_end = 0;
  for (const auto& l : e["levels"]) {
    ASSERT_TRUE(l["runout_m"].is_number()) << l.dump();
    const bool expect = l["runout_m"].get<double>() >= end_s - l["dx_m"].get<double>();
    EXPECT_EQ(l["runout_at_flume_end"].get<bool>(), expect) << l.dump() << " end " << end_s;
    at_end += expect;
  }
  std::printf("levels at the end: %d of 3 (end s = %.4f m): %s\n", at_end, end_s, e["order_note"].get<std::string>().c_str());
  ASSERT_GT(at_end, 0) << e.dump() << " end " << end_s;  // (else this flume is too long to test anything)
  EXPECT_TRUE(e["observed_order"].is_null());
  EXPECT_TRUE(e["richardson_runout_m"].is_null());
  EXPECT_NE(e["order_note"].get<std::string>().find("at the flume's end"), std::string::npos) << e["order_note"];
}

TEST(ErrorEstimate, NeedsAFlume) {
  nlohmann::json doc = test::scene_doc("still-water-2d.json");
  doc["error_estimate"] = true;
  const SceneLoad load = parse_scene(doc);
  ASSERT_FALSE(load.ok());
  EXPECT_EQ(load.violations[0].pointer, "/error_estimate");
}
