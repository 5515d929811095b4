// The list-free neighbour scan (cell_scan.hpp) against brute force, and a simulation on it against the same
// simulation on the Verlet list.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "point_sets.hpp"
#include "scene_fixture.hpp"
#include "snowsph/cell_scan.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/simulation.hpp"

using namespace snowsph;

namespace {

using test::random_points;

// Bins the points, moves each by up to `shift` (less than half the grid's skin), then checks that the scan of
// every point finds every other point within r (fluid ones only when asked) and none beyond r plus the
// documented margin (and that much again for the float test's own rounding), without duplicates.
void check_scan(const Box& box, std::array<bool, 3> periodic, int dim, unsigned seed) {
  const double r = 0.06, skin = 0.1 * r;
  std::vector<Vec3> p = random_points(dim == 2 ? 3000 : 8000, box, dim, seed);
  std::vector<std::uint8_t> fluid(p.size());
  std::mt19937 rng(seed + 7);
  for (auto& f : fluid) f = std::uniform_int_distribution<int>(0, 2)(rng) > 0;
  NeighborhoodSearch ns(r + skin, box, periodic, dim);
  ns.update(p);
  CellScan scan(r);
  scan.rebin(ns, fluid);
  std::normal_distribution<double> u(0, 1);
  for (auto& x : p) {  // by 0.49 skin each, in a random direction
    Vec3 d{};
    for (int a = 0; a < dim; ++a) d[a] = u(rng);
    x = ns.wrap(x + d * (0.49 * skin / std::sqrt(dot(d, d))));
  }
  scan.refresh(p, 2);
  const Vec3 size = box.size();
  const double margin = 8.0 * 1.1920929e-7 * std::max({size.x, size.y, size.z});
  std::vector<std::uint32_t> buf(scan.capacity());
  std::size_t found = 0;
  for (bool fluid_only : {false, true})
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::size_t m = scan.neighbors(i, p[i], fluid_only, buf.data());
      ASSERT_LE(m, scan.capacity());
      std::vector<std::uint32_t> got(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(m));
      std::sort(got.begin(), got.end());
      ASSERT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end()) << "duplicate partner of " << i;
      for (const std::uint32_t j : got) {
        ASSERT_NE(j, i);
        const Vec3 d = ns.displacement(p[i], p[j]);
        ASSERT_LT(std::sqrt(dot(d, d)), r + 2 * margin) << i << " " << j;  // margin, plus its own rounding
        if (fluid_only) {
          ASSERT_TRUE(fluid[j]);
        }
      }
      for (std::size_t j = 0; j < p.size(); ++j) {
        if (j == i || (fluid_only && !fluid[j])) continue;
        const Vec3 d = ns.displacement(p[i], p[j]);
        if (dot(d, d) < r * r) {
          ASSERT_TRUE(std::binary_search(got.begin(), got.end(), static_cast<std::uint32_t>(j)))
              << "point " << i << " misses " << j << " at " << std::sqrt(dot(d, d));
          ++found;
        }
      }
    }
  EXPECT_GT(found, p.size() * 4);  // the sets are dense enough for the test to mean something
}

}  // namespace

TEST(CellScan, FindsEveryPairAfterPointsMovedWithinTheSkin) {
  const Box box{{0, 0, 0}, {1, 0.7, 0.5}};
  for (int dim : {2, 3})
    for (unsigned seed : {1u, 2u}) check_scan(box, {false, false, false}, dim, seed);
}

TEST(CellScan, PeriodicAxesUseTheMinimumImage) {
  const Box box{{-0.5, 0, 0}, {0.5, 0.6, 0.4}};
  check_scan(box, {true, false, false}, 3, 3);
  check_scan(box, {true, true, true}, 3, 4);
  check_scan(box, {false, true, false}, 2, 5);
}

TEST(CellScan, SimulationMatchesTheVerletListAndTheThreadCount) {
  // The 3-D dam break, 40 steps: the scan sees the same pairs as the list (plus ones where the kernel is
  // exactly zero), so the two differ only in the order of the sums (rounding). The pair loops run in float
  // (rates_fused.cpp): a float rounding of the acceleration, about 1e-7 of the pressure terms' sum (some
  // 1e-4 m/s^2), over 40 steps of 1e-4 s moves a particle by about 1e-9 m at most (measured: 1.2e-10 m).
  // A particle near a cell face may then take another slot in the cell order: compared by id.
  Scene s = test::load_scene("dambreak-3d.json", {{"resolution", {{"dx", 0.02}}}});
  SolverConfig scan_cfg = s.solver;
  scan_cfg.neighbors = NeighborStorage::CellScan;
  Simulation list(s.solver, build_particles(s.solver, s.geometry), 2);
  Simulation one(scan_cfg, build_particles(scan_cfg, s.geometry), 1);
  Simulation two(scan_cfg, build_particles(scan_cfg, s.geometry), 2);
  for (int k = 0; k < 40; ++k) { ASSERT_TRUE(list.step()); ASSERT_TRUE(one.step()); ASSERT_TRUE(two.step()); }
  EXPECT_EQ(one.mean_neighbors(), list.mean_neighbors());
  ASSERT_EQ(one.particles().size(), list.particles().size());
  double dx = 0, drho = 0, speed = 0;
  std::vector<std::size_t> slot_of(one.particles().size());  // the list run's slot of each id
  for (std::size_t i = 0; i < list.particles().size(); ++i) slot_of[list.particles().id[i]] = i;
  for (std::size_t i = 0; i < one.particles().size(); ++i) {
    const std::size_t l = slot_of[one.particles().id[i]];
    const Vec3 d = one.particles().x[i] - list.particles().x[l];
    dx = std::max(dx, std::sqrt(dot(d, d)));
    drho = std::max(drho, std::abs(one.particles().rho[i] - list.particles().rho[l]));
    speed = std::max(speed, norm(list.particles().v[l]));
    // Each particle's partners come in slot order and its sum is one thread's: bit for bit.
    ASSERT_EQ(one.particles().x[i].z, two.particles().x[i].z);
    ASSERT_EQ(one.particles().rho[i], two.particles().rho[i]);
  }
  EXPECT_GT(speed, 0.01);  // the water moves
  EXPECT_LT(dx, 1e-9);
  EXPECT_LT(drho, 1e-9 * s.solver.rho0);
}

TEST(CellScan, RefusedWithViscosity) {
  Scene s = test::load_scene("dambreak-3d.json");
  s.solver.neighbors = NeighborStorage::CellScan;
  s.solver.material.viscosity = 1e-3;
  EXPECT_THROW(Simulation(s.solver, build_particles(s.solver, s.geometry), 1), std::invalid_argument);
}
