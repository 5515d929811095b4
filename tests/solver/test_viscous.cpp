// The Newtonian viscous term (stress-tensor form, eq 25-28) on a decaying shear wave in a doubly periodic box
// - also exercises periodic axes - and two simulations with different h running side by side.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "snowsph/geometry.hpp"
#include "snowsph/simulation.hpp"

using namespace snowsph;

namespace {
// u_x = U sin(2 pi y / L) decays as exp(-nu k^2 t), k = 2 pi / L.
struct ShearWave { double measured, exact; };
ShearWave shear_wave(int n, double t_end, ViscousOperator op) {
  SolverConfig c;
  c.dim = 2;
  c.dx = 1.0 / n;
  c.gravity = {};
  c.rho0 = 1;
  c.sound_speed = 1.0;
  c.material.viscosity = 0.01;  // nu = 0.01 m^2/s
  c.material.viscous_operator = op;
  c.art_visc.alpha = 0;
  c.art_visc.beta = 0;
  c.domain = {{0, 0, 0}, {1, 1, 0}};
  c.periodic = {true, true, false};
  Geometry g;
  g.blocks.push_back({{{0, 0, 0}, {1, 1, 0}}, {}, false});
  Particles P = build_particles(c, g);
  const double U = 1e-3, k = 2 * std::numbers::pi;
  for (std::size_t i = 0; i < P.size(); ++i) P.v[i].x = U * std::sin(k * P.x[i].y);
  Simulation sim(c, std::move(P), 2);
  while (sim.time() < t_end) EXPECT_TRUE(sim.step());
  // Amplitude by projection on the sine mode.
  double num = 0, den = 0;
  for (std::size_t i = 0; i < sim.particles().size(); ++i) {
    const double s = std::sin(k * sim.particles().x[i].y);
    num += sim.particles().v[i].x * s;
    den += s * s;
  }
  return {num / den, U * std::exp(-0.01 * k * k * sim.time())};
}
}  // namespace

TEST(Viscous, ShearWaveDecayRate) {
  for (const auto op : {ViscousOperator::StressTensor, ViscousOperator::Morris}) {
    const auto r = shear_wave(40, 1.0, op);
    const double err = std::abs(r.measured - r.exact) / r.exact;
    std::printf("shear wave, 40x40, t = 1 s, %s operator: amplitude %.4e vs exact %.4e, relative error %.4f\n",
                op == ViscousOperator::Morris ? "morris" : "stress_tensor", r.measured, r.exact, err);
    EXPECT_LT(err, 0.05);
  }
}

TEST(Simulation, TwoSimulationsWithDifferentHSideBySide) {
  // No shared state: interleaving two runs gives exactly what each gives alone.
  auto make = [](double hf) {
    SolverConfig c;
    c.dim = 2; c.dx = 0.01; c.h_factor = hf; c.reference_depth = 0.1;
    c.gravity = {0, -9.81, 0};
    c.domain = {{-0.05, -0.05, 0}, {0.35, 0.3, 0}};
    Geometry g;
    g.blocks.push_back({{{0, 0, 0}, {0.1, 0.1, 0}}, {}, true});
    Wall t; t.box = {{0, 0, 0}, {0.3, 0.2, 0}};
    g.walls.push_back(t);
    return Simulation(c, build_particles(c, g), 1);
  };
  Simulation a = make(1.2), b = make(1.6), a_alone = make(1.2);
  for (int k = 0; k < 100; ++k) { ASSERT_TRUE(a.step()); ASSERT_TRUE(b.step()); }
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(a_alone.step());
  EXPECT_NE(a.time(), b.time());
  for (std::size_t i = 0; i < a.particles().size(); ++i) ASSERT_EQ(a.particles().x[i].y, a_alone.particles().x[i].y);
}
