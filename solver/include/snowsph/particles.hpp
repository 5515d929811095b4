// Particle state in structure-of-arrays form. Fluid (snow/water) and boundary particles live in one set so a
// single neighbour search serves both; `kind` tells them apart.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "snowsph/vec.hpp"

namespace snowsph {

// A value per particle, by index: how the writers take a field they may pull as they write (no copy per
// particle: at 10^6 particles a frame's copies were more memory than the step's own arrays).
using ParticleField = std::function<double(std::size_t)>;

enum class Kind : std::uint8_t { Fluid = 0, Wall = 1, Obstacle = 2 };

struct Particles {
  std::vector<Vec3> x;             // position, m
  std::vector<Vec3> v;             // velocity, m/s (always 0 for boundary particles)
  std::vector<double> rho;         // density, kg/m^3
  std::vector<double> mass;        // kg
  std::vector<Kind> kind;
  std::vector<std::uint32_t> id;   // original index, stable under reordering
  // Wall particles: unit normal of their wall face (towards the fluid) and depth behind the face, m; used to
  // extrapolate no-slip velocities for the viscous terms (Morris, Fox & Zhu 1997). Zero for fluid. A
  // Simulation of an inviscid material drops both (no term reads them; 32 B per particle): empty there.
  std::vector<Vec3> wall_normal;
  std::vector<double> wall_depth;

  std::size_t size() const { return x.size(); }
  bool is_fluid(std::size_t i) const { return kind[i] == Kind::Fluid; }
  void add(const Vec3& pos, const Vec3& vel, double density, double m, Kind k) {
    id.push_back(static_cast<std::uint32_t>(x.size()));
    x.push_back(pos); v.push_back(vel); rho.push_back(density); mass.push_back(m); kind.push_back(k);
    wall_normal.push_back(Vec3{}); wall_depth.push_back(0.0);
  }
  std::size_t count(Kind k) const {
    std::size_t n = 0;
    for (auto q : kind) n += (q == k);
    return n;
  }
};

// The particles an output holds: all, the fluid (snow, water) only, or the boundary (walls and obstacles)
// only. The boundary does not move, so the VTK and HDF5 writers put it out once (docs/output-format.md).
enum class ParticleGroup { All, Fluid, Boundary };

// A group's particles in index order, one after the other: the writers ask for their values in order, so the
// next one is found by walking on from the last (no index list: an output's memory stays a few hundred kB
// whatever the particle count).
struct GroupWalk {
  const Particles& P;
  ParticleGroup group;
  std::size_t i = 0;
  bool holds(std::size_t q) const {
    return group == ParticleGroup::All || (P.kind[q] == Kind::Fluid) == (group == ParticleGroup::Fluid);
  }
  std::size_t count() const {
    std::size_t n = 0;
    for (std::size_t q = 0; q < P.size(); ++q) n += holds(q);
    return n;
  }
  std::size_t next() {
    while (!holds(i)) ++i;
    return i++;
  }
};

}  // namespace snowsph
