// Monaghan's (2000) artificial stress (physics::artificial_stress, the /artificial_stress/epsilon parameter):
// the pair term itself, and what it is for. Spreading snow clumps (docs/kato.md, session 29: by 1 s on the
// slope most of the Kato preview's snow lies within dx/2 of another particle, drawn together by the equation
// of state's tension); the term keeps it apart. Off (the default) it is compiled out of the pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "scene_fixture.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/physics.hpp"
#include "snowsph/simulation.hpp"

using namespace snowsph;
using test::load_scene;

TEST(ArtificialStress, RepelsOnlyUnderTensionAndOnlyUpClose) {
  const double pr2_tension = -2.0, pr2_compression = 3.0;  // p / rho^2 of a particle, m^5/(kg s^2)
  EXPECT_EQ(physics::artificial_stress(0.0, pr2_tension, pr2_tension, 1.0), 0.0);       // off
  EXPECT_EQ(physics::artificial_stress(0.2, pr2_compression, 0.0, 1.0), 0.0);            // no tension
  EXPECT_DOUBLE_EQ(physics::artificial_stress(0.2, pr2_tension, pr2_compression, 1.0), 0.4);  // R_i only
  EXPECT_DOUBLE_EQ(physics::artificial_stress(0.2, pr2_tension, pr2_tension, 1.0), 0.8);       // R_i + R_j
  // (W(r)/W(dx))^4: a sixteenth at half the kernel's value, nothing at its edge.
  EXPECT_DOUBLE_EQ(physics::artificial_stress(0.2, pr2_tension, pr2_tension, 0.5), 0.05);
  EXPECT_EQ(physics::artificial_stress(0.2, pr2_tension, pr2_tension, 0.0), 0.0);
}

namespace {
// The share of the snow within dx/2 of another snow particle (brute force), after the Kato preview's first
// second: the release has fallen, hit the slope and spread down it.
double clumped_share_at_1s(double epsilon) {
  const Scene s = load_scene("kato-a-preview.json",
                             {{"end_time", 1.0}, {"output", {{"frame_interval", 0}}},
                              {"artificial_stress", {{"epsilon", epsilon}}}});
  Simulation sim(s.solver, build_particles(s.solver, s.geometry), 2);
  while (sim.time() < 1.0 - 1e-9) {
    if (!sim.step(1.0 - sim.time())) return -1;
  }
  const Particles& P = sim.particles();
  std::vector<Vec3> x;
  for (std::size_t i = 0; i < P.size(); ++i)
    if (P.is_fluid(i)) x.push_back(P.x[i]);
  const double d2 = 0.25 * s.solver.dx * s.solver.dx;
  std::size_t close = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = 0; j < x.size(); ++j)
      if (i != j && dot(x[i] - x[j], x[i] - x[j]) < d2) { ++close; break; }
  return static_cast<double>(close) / static_cast<double>(x.size());
}
}  // namespace

// Measured (session 29, seed-free lattice release): 84-85 % without the term, about 1 % with epsilon = 0.5.
TEST(ArtificialStress, KeepsSpreadingSnowFromClumping) {
  const double without = clumped_share_at_1s(0.0), with = clumped_share_at_1s(0.5);
  std::printf("Kato preview at 1 s, snow within dx/2 of another: %.1f %% without, %.1f %% with epsilon = 0.5\n",
              100 * without, 100 * with);
  ASSERT_GE(without, 0.0) << "the run without the term stopped";
  ASSERT_GE(with, 0.0) << "the run with the term stopped";
  EXPECT_GT(without, 0.5);
  EXPECT_LT(with, 0.1);
}

// The term is in both force loops: the one-pass float loop (rates_fused.cpp: inviscid and implicit runs) and
// the two-pass double loops (rates.cpp: explicit viscosity). The 3-D dam break with its water thinned by 1 %
// (the whole block in tension), one step each way: the two agree to float rounding, and the term itself moves
// the accelerations by far more than that (so a loop without it would fail).
TEST(ArtificialStress, OnePassAndTwoPassLoopsAgree) {
  const auto run = [](double epsilon, double viscosity) {
    Scene s = load_scene("dambreak-3d.json", {{"resolution", {{"dx", 0.02}}}, {"artificial_stress", {{"epsilon", epsilon}}}});
    s.solver.material.viscosity = viscosity;  // > 0: explicit Newtonian, the two-pass loops
    Particles P = build_particles(s.solver, s.geometry);
    for (std::size_t i = 0; i < P.size(); ++i)
      if (P.is_fluid(i)) P.rho[i] *= 0.99;
    Simulation sim(s.solver, P, 2);
    EXPECT_TRUE(sim.step());
    std::vector<Vec3> a(P.size());
    for (std::size_t i = 0; i < P.size(); ++i) a[i] = sim.acceleration(i);
    return a;
  };
  const auto one = run(0.5, 0.0), two = run(0.5, 1e-12), off = run(0.0, 0.0);
  double scale = 0, diff = 0, effect = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    scale = std::max(scale, norm(one[i]));
    diff = std::max(diff, norm(one[i] - two[i]));
    effect = std::max(effect, norm(one[i] - off[i]));
  }
  std::printf("largest |a| %.4g m/s^2; one pass against two: %.3g; the term's effect: %.3g\n", scale, diff, effect);
  EXPECT_LT(diff, 1e-4 * scale);
  EXPECT_GT(effect, 100 * diff);
}
