// Scene geometry -> particles, as one side-effect-free step: build_particles() reads a typed description and
// returns a new particle set. Primitives: fluid blocks; tanks (walls facing in), solid boxes standing in the
// flow (walls facing out) and rectangles (segments in 2-D) with a fluid side. Each wall is `layers` rows of
// fixed "dynamic boundary" particles at spacing dx in the wall; row k lies (1/2 + k*layer_spacing) dx behind
// the wall surface, so the first row sits one dx from the nearest fluid particle (the fluid lattice is
// cell-centred: a block's particles sit dx/2 inside its faces), and successive rows are staggered.
#pragma once

#include <cstdint>
#include <vector>

#include "snowsph/config.hpp"
#include "snowsph/flume.hpp"
#include "snowsph/particles.hpp"

namespace snowsph {

struct FluidBlock {
  Box box;               // the fluid volume, m; particles fill it on a cell-centred lattice of spacing dx
  Vec3 velocity{};       // initial velocity, m/s
  bool hydrostatic = true;  // initial density from the hydrostatic pressure under the block's top face
  // Lattice: cell-centred (particles dx/2 inside the faces, volume exact) or on the nodes including the faces
  // (n = L/dx + 1 per axis: the 31^3 particles of Abdelrazek et al.'s 0.3 m cube at dx = 0.01 m).
  bool nodes = false;
  // Jitter: each particle moved off its lattice site by up to jitter dx on every axis (uniform, independent
  // per axis), by a counter-based generator of (seed, lattice index): the same scene gives the same
  // particles, on any machine and in any order of construction. 0 (the default): the lattice itself. What it
  // is for: an ensemble of releases that differ only in the particles' arrangement, to measure how much of a
  // result is the arrangement's (docs/kato.md, the lattice's share of the run-out).
  double jitter = 0;
  std::uint64_t seed = 1;
};

// The region a block's lattice fills, each particle with its cell of dx a side: per axis a < dim, n[a]
// particles over [lo[a], lo[a] + n[a] dx]. A cell-centred lattice fills its box (to the rounding of
// box/dx); a nodes lattice reaches dx/2 beyond each face. (The per-job error estimate re-cuts the release at
// a coarser dx to fill the same region, so that every level releases the same snow.)
struct LatticeFill {
  Vec3 lo;
  long long n[3] = {1, 1, 1};
};
LatticeFill lattice_fill(const FluidBlock& b, double dx, int dim);

// Profile: a flume surface (FlumeProfile) extruded across `width`, fluid above. Cylinder: a solid upright
// cylinder (a stake) standing on z = base.z, fluid outside.
enum class WallType { Tank, SolidBox, Rectangle, Profile, Cylinder };

struct Wall {
  WallType type = WallType::Tank;
  Box box;               // Tank: the inner (fluid) region; SolidBox: the solid. m
  bool open_top = true;  // Tank only: no wall on the top face (the face against gravity's axis)
  Vec3 origin, u, v;     // Rectangle: corner and edge vectors (v unused in 2-D), m
  bool flip = false;     // Rectangle: the fluid side is +n, n = u x v (3-D) or u rotated +90 deg (2-D); flip: -n
  bool tile = false;     // Rectangle: one tile of a periodic axis, so no points on the far edges
  FlumeProfile profile;  // Profile only
  double width = 0;      // Profile: lateral extent, centred on y = 0, m
  Vec3 base;             // Cylinder: centre of the base, m
  double radius = 0, height = 0;  // Cylinder, m
  Kind kind = Kind::Wall;
};

struct Geometry {
  std::vector<FluidBlock> blocks;
  std::vector<Wall> walls;
  int boundary_layers = 2;          // rows of boundary particles per wall
  double boundary_layer_spacing = 0.5;  // distance between rows, in dx
};

// The fluid and boundary particles of a scene. Boundary particles touching the fluid at t = 0 start at the
// hydrostatic density of the fluid above them, the others at rho0, so a fluid at rest starts near balance.
Particles build_particles(const SolverConfig& cfg, const Geometry& geo);

// Number of particles build_particles would make, without making them (for `snowsph check` and limits).
// With a limit, counting stops as soon as the total exceeds it: over_limit is then set and the counts are
// lower bounds. (The service checks its particle cap with it: a tiny dx asked for over HTTP must not cost
// the server the seconds an exact count of 10^8 particles takes.)
struct ParticleCounts {
  std::size_t fluid = 0, boundary = 0;
  bool over_limit = false;
};
ParticleCounts count_particles(const SolverConfig& cfg, const Geometry& geo,
                               std::size_t limit = static_cast<std::size_t>(-1));

}  // namespace snowsph
