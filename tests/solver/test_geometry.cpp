// Geometry primitives -> particles: counts, wall rows behind the surface, fluid side of rectangles and solid
// boxes, no duplicates, and count_particles() agreeing with build_particles().
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include "snowsph/geometry.hpp"

using namespace snowsph;

namespace {
SolverConfig config(int dim) {
  SolverConfig c;
  c.dim = dim;
  c.dx = 0.1;
  c.gravity = dim == 2 ? Vec3{0, -9.81, 0} : Vec3{0, 0, -9.81};
  c.reference_depth = 1;
  c.domain = {{-2, -2, -2}, {3, 3, 3}};
  return c;
}
void expect_unique(const Particles& P) {
  std::set<std::tuple<long, long, long>> seen;
  for (const auto& x : P.x)
    EXPECT_TRUE(seen.insert({std::lround(x.x * 1e6), std::lround(x.y * 1e6), std::lround(x.z * 1e6)}).second);
}
}  // namespace

TEST(Geometry, FluidBlockLatticeAndHydrostatics) {
  const SolverConfig c = config(2);
  Geometry g;
  g.blocks.push_back({{{0, 0, 0}, {1.0, 0.5, 0}}, {}, true});
  const Particles P = build_particles(c, g);
  ASSERT_EQ(P.size(), 50u);
  EXPECT_DOUBLE_EQ(P.x[0].x, 0.05);
  EXPECT_DOUBLE_EQ(P.mass[0], 1000 * 0.01);
  // Deeper particles are denser; the top row's density matches depth dx/2.
  double top = 0, bottom = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (std::abs(P.x[i].y - 0.45) < 1e-9) top = P.rho[i];
    if (std::abs(P.x[i].y - 0.05) < 1e-9) bottom = P.rho[i];
  }
  EXPECT_GT(bottom, top);
  EXPECT_GT(top, 1000.0);
}

TEST(Geometry, JitteredBlockStaysNearItsLatticeAndIsReproducible) {
  const SolverConfig c = config(3);
  Geometry g;
  g.blocks.push_back({{{0, 0, 0}, {0.6, 0.5, 0.4}}, {}, false});
  const Particles lattice = build_particles(c, g);
  g.blocks[0].jitter = 0.2;
  const Particles a = build_particles(c, g), again = build_particles(c, g);
  g.blocks[0].seed = 2;
  const Particles b = build_particles(c, g);
  ASSERT_EQ(a.size(), lattice.size());
  ASSERT_EQ(b.size(), lattice.size());
  double largest = 0, differ = 0;
  Vec3 mean{};
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Vec3 d = a.x[i] - lattice.x[i];
    for (int k = 0; k < 3; ++k) largest = std::max(largest, std::abs(d[k]));
    mean += d * (1.0 / static_cast<double>(a.size()));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.x[i][k], again.x[i][k]);  // the same seed: the same bits
    differ = std::max(differ, norm(a.x[i] - b.x[i]));
    EXPECT_EQ(a.mass[i], lattice.mass[i]);
  }
  EXPECT_LE(largest, 0.2 * c.dx);
  EXPECT_GT(largest, 0.15 * c.dx);  // 120 particles x 3 axes of a uniform [-0.02, 0.02) m reach near the edge
  EXPECT_LT(norm(mean), 0.2 * c.dx / 5);  // centred (the mean of 120 offsets of sd 0.0115 dx per axis)
  EXPECT_GT(differ, 0.05 * c.dx);         // another seed, another arrangement
}

TEST(Geometry, TankRowsLieBehindTheWalls) {
  for (int dim : {2, 3}) {
    const SolverConfig c = config(dim);
    Geometry g;
    Wall t;
    t.box = {{0, 0, 0}, {1, 1, 1}};
    t.open_top = true;
    g.walls.push_back(t);
    const Particles P = build_particles(c, g);
    expect_unique(P);
    EXPECT_EQ(P.size(), count_particles(c, g).boundary);
    for (const auto& x : P.x) {
      // Every wall particle lies outside the inner box, at most (1/2 + 1/2) dx behind a face.
      bool inside = true;
      for (int a = 0; a < dim; ++a) inside = inside && x[a] > 0 && x[a] < 1;
      EXPECT_FALSE(inside);
      for (int a = 0; a < dim; ++a) {
        EXPECT_GE(x[a], -0.1 - 1e-9);
        EXPECT_LE(x[a], 1.1 + 1e-9);
      }
      EXPECT_LE(x[dim - 1], 1.1 + 1e-9);  // open top: nothing above the side walls' tops
    }
  }
}

TEST(Geometry, ClosedTankHasATop) {
  const SolverConfig c = config(2);
  Geometry g;
  Wall t;
  t.box = {{0, 0, 0}, {1, 1, 0}};
  t.open_top = false;
  g.walls.push_back(t);
  const Particles P = build_particles(c, g);
  std::size_t above = 0;
  for (const auto& x : P.x) above += x.y > 1;
  EXPECT_GT(above, 10u);
}

TEST(Geometry, SolidBoxRowsLieInside) {
  const SolverConfig c = config(3);
  Geometry g;
  Wall b;
  b.type = WallType::SolidBox;
  b.kind = Kind::Obstacle;
  b.box = {{0, 0, 0}, {0.4, 0.4, 0.4}};
  g.walls.push_back(b);
  const Particles P = build_particles(c, g);
  ASSERT_GT(P.size(), 0u);
  expect_unique(P);
  for (std::size_t i = 0; i < P.size(); ++i) {
    EXPECT_EQ(P.kind[i], Kind::Obstacle);
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(P.x[i][a], 0.05 - 1e-9);  // first row dx/2 inside the faces
      EXPECT_LE(P.x[i][a], 0.35 + 1e-9);
    }
  }
}

TEST(Geometry, RectangleRowsOnTheOtherSideOfTheFluid) {
  for (bool flip : {false, true}) {
    const SolverConfig c = config(2);
    Geometry g;
    Wall r;
    r.type = WallType::Rectangle;
    r.origin = {0, 0, 0};
    r.u = {1, 0, 0};  // normal (u turned +90 deg) is +y: fluid above, rows below
    r.flip = flip;
    g.walls.push_back(r);
    const Particles P = build_particles(c, g);
    EXPECT_EQ(P.size(), 11u + 10u);  // row 0: nodes; row 1: staggered, one fewer
    for (const auto& x : P.x) EXPECT_LT(flip ? -x.y : x.y, 0.0);
  }
  // 3-D: n = u x v.
  const SolverConfig c = config(3);
  Geometry g;
  Wall r;
  r.type = WallType::Rectangle;
  r.origin = {0, 0, 0};
  r.u = {1, 0, 0};
  r.v = {0, 0.5, 0};
  g.walls.push_back(r);
  const Particles P = build_particles(c, g);
  EXPECT_EQ(P.size(), 11u * 6u + 10u * 5u);
  for (const auto& x : P.x) EXPECT_LT(x.z, 0.0);
}

TEST(Geometry, SharedPositionsAreNotDoubled) {
  const SolverConfig c = config(2);
  Geometry g;
  Wall t;
  t.box = {{0, 0, 0}, {1, 1, 0}};
  g.walls.push_back(t);
  g.walls.push_back(t);  // the same tank twice
  EXPECT_EQ(build_particles(c, g).size(), count_particles(c, {{}, {t}, 2, 0.5}).boundary);
}

// A wall particle within 2h of fluid starts at the density under the highest fluid surface among its fluid
// partners within 2h (brute force here; build_particles() searches only the walls in reach of fluid), and
// any other wall at rho0. Two blocks with different tops, so the maximum matters.
TEST(Geometry, WallsStartAtTheHydrostaticDensityOfTheFluidTheyTouch) {
  const SolverConfig c = config(3);
  Geometry g;
  g.blocks.push_back({{{0, 0, 0}, {0.6, 0.6, 0.5}}, {}, true});
  g.blocks.push_back({{{0.6, 0, 0}, {1.2, 0.6, 0.8}}, {}, true});
  Wall t;
  t.box = {{0, 0, 0}, {1.2, 0.6, 1.0}};
  g.walls.push_back(t);
  const Particles P = build_particles(c, g);
  const double r2 = 4 * c.h() * c.h();
  std::size_t touching = 0, free = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    if (P.is_fluid(i)) continue;
    double top = -1e300;
    for (std::size_t j = 0; j < P.size(); ++j) {
      if (!P.is_fluid(j)) continue;
      const Vec3 d = P.x[i] - P.x[j];
      if (dot(d, d) < r2) top = std::max(top, P.x[j].x < 0.6 ? 0.5 : 0.8);
    }
    double expected = c.rho0;
    if (top > -1e299) {
      ++touching;
      const double depth = top - P.x[i].z;
      if (depth > 0) expected = c.rho0 * std::pow(1.0 + c.rho0 * 9.81 * depth / c.tait_B(), 1.0 / c.gamma);
    } else {
      ++free;
    }
    EXPECT_DOUBLE_EQ(P.rho[i], expected) << "wall particle at " << P.x[i].x << ", " << P.x[i].y << ", " << P.x[i].z;
  }
  EXPECT_GT(touching, 100u);
  EXPECT_GT(free, 100u);  // the side walls above z = 0.8 + 2h
}

// count_particles() with a limit: exact below it, and above it stops early with lower bounds.
TEST(Geometry, CountStopsAtTheLimit) {
  for (int dim : {2, 3}) {
    const SolverConfig c = config(dim);
    Geometry g;
    g.blocks.push_back({{{0, 0, 0}, {1.0, 0.5, dim == 3 ? 0.5 : 0.0}}, {}, true});
    Wall t;
    t.box = {{0, 0, 0}, {1, 1, 1}};
    g.walls.push_back(t);
    const Particles P = build_particles(c, g);
    const ParticleCounts all = count_particles(c, g);
    EXPECT_FALSE(all.over_limit);
    EXPECT_EQ(all.fluid + all.boundary, P.size());
    const ParticleCounts at = count_particles(c, g, P.size());  // the limit itself is allowed
    EXPECT_FALSE(at.over_limit);
    EXPECT_EQ(at.fluid + at.boundary, P.size());
    const ParticleCounts walls_over = count_particles(c, g, all.fluid + 10);
    EXPECT_TRUE(walls_over.over_limit);
    EXPECT_EQ(walls_over.fluid, all.fluid);
    EXPECT_EQ(walls_over.boundary, 11u);  // stopped at the first particle beyond the limit
    const ParticleCounts fluid_over = count_particles(c, g, all.fluid - 1);
    EXPECT_TRUE(fluid_over.over_limit);
    EXPECT_EQ(fluid_over.fluid, all.fluid);  // a block is counted whole
    EXPECT_EQ(fluid_over.boundary, 0u);
  }
  // A block of 10^27 points: counted in no time, and no overflow.
  SolverConfig c = config(3);
  c.dx = 1e-9;
  Geometry g;
  g.blocks.push_back({{{0, 0, 0}, {1, 1, 1}}, {}, true});
  const ParticleCounts huge = count_particles(c, g, 1'000'000);
  EXPECT_TRUE(huge.over_limit);
  EXPECT_EQ(huge.fluid, static_cast<std::size_t>(1e18));
}
