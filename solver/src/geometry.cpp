#include "snowsph/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <unordered_set>

#include "snowsph/neighbor_search.hpp"

namespace snowsph {
namespace {

// Number of lattice intervals along a length (at least 1, so a thin wall still gets particles).
int intervals(double len, double dx) { return std::max(1, static_cast<int>(std::lround(len / dx))); }

int up_axis(int dim) { return dim - 1; }

// Points of one fluid block along axis a (a < dim).
long long block_axis_points(const FluidBlock& b, const SolverConfig& c, int a) {
  const long long extra = b.nodes ? 1 : 0;  // a node lattice has one more point per axis
  return std::max(0LL, std::llround((b.box.max[a] - b.box.min[a]) / c.dx) + extra);
}

// SplitMix64 (Steele, Lea & Flood 2014): a well-mixed 64-bit hash of a counter, so a jittered particle's
// offset depends on (seed, its lattice index, axis) alone.
std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
// Uniform in [-1, 1) from the hash's top 53 bits.
double unit_offset(std::uint64_t seed, std::uint64_t index, int axis) {
  const std::uint64_t h = splitmix64(splitmix64(seed) ^ splitmix64(3 * index + static_cast<std::uint64_t>(axis)));
  return 2.0 * (static_cast<double>(h >> 11) * 0x1.0p-53) - 1.0;
}

// Calls emit(p) for the points of one fluid block (cell-centred or node lattice, jittered if asked).
void block_points(const FluidBlock& b, const SolverConfig& c, const std::function<void(const Vec3&)>& emit) {
  long long n[3] = {1, 1, 1};
  const double shift = b.nodes ? 0.0 : 0.5;     // cell-centred: dx/2 inside the faces
  for (int a = 0; a < c.dim; ++a) n[a] = block_axis_points(b, c, a);
  const double amp = b.jitter * c.dx;
  for (long long k = 0; k < n[2]; ++k)
    for (long long j = 0; j < n[1]; ++j)
      for (long long i = 0; i < n[0]; ++i) {
        Vec3 p{b.box.min.x + (i + shift) * c.dx, b.box.min.y + (j + shift) * c.dx, 0.0};
        p.z = c.dim == 3 ? b.box.min.z + (k + shift) * c.dx : 0.0;
        if (amp > 0) {
          const auto index = static_cast<std::uint64_t>(i + n[0] * (j + n[1] * k));
          for (int a = 0; a < c.dim; ++a) p[a] += amp * unit_offset(b.seed, index, a);
        }
        emit(p);
      }
}

// Nodes of the axis-aligned face {x_a = coord} of box B, spacing close to dx, edges included.
void face_points(const Box& B, int a, double coord, const SolverConfig& c,
                 const std::function<void(const Vec3&)>& emit) {
  int t[2] = {-1, -1}, nt = 0;
  for (int b = 0; b < c.dim; ++b) if (b != a) t[nt++] = b;
  int n0 = nt > 0 ? intervals(B.max[t[0]] - B.min[t[0]], c.dx) : 0;
  int n1 = nt > 1 ? intervals(B.max[t[1]] - B.min[t[1]], c.dx) : 0;
  for (int j = 0; j <= n1; ++j)
    for (int i = 0; i <= n0; ++i) {
      Vec3 p;
      p[a] = coord;
      if (nt > 0) p[t[0]] = B.min[t[0]] + (B.max[t[0]] - B.min[t[0]]) * i / n0;
      if (nt > 1) p[t[1]] = B.min[t[1]] + (B.max[t[1]] - B.min[t[1]]) * j / n1;
      emit(p);
    }
}

// Calls emit(p, n, d) for every wall particle: position, unit normal of its wall face towards the fluid, and
// its depth behind the face (for the no-slip extrapolation of the viscous terms).
using WallEmit = std::function<void(const Vec3&, const Vec3&, double)>;
void wall_points(const Wall& w, const SolverConfig& c, int layers, double spacing, const WallEmit& emit) {
  for (int k = 0; k < layers; ++k) {
    const double d = (0.5 + k * spacing) * c.dx;  // distance of row k behind the wall surface
    if (w.type == WallType::Rectangle) {
      Vec3 nrm = c.dim == 3 ? cross(w.u, w.v) : Vec3{-w.u.y, w.u.x, 0};
      nrm *= (w.flip ? -1.0 : 1.0) / norm(nrm);
      const int nu = intervals(norm(w.u), c.dx), nv = c.dim == 3 ? intervals(norm(w.v), c.dx) : 0;
      // Odd rows are shifted by half a spacing along the wall (staggered) and have one point fewer; a tile
      // drops the far edge, which the periodic wrap makes the near one.
      const double s = (k % 2) ? 0.5 : 0.0;
      const int less = (k % 2 || w.tile) ? 1 : 0;
      const int mu = nu - less, mv = c.dim == 3 ? nv - less : nv;
      for (int j = 0; j <= mv; ++j)
        for (int i = 0; i <= mu; ++i) {
          Vec3 p = w.origin + ((i + s) / nu) * w.u - d * nrm;
          if (c.dim == 3) p += ((j + s) / nv) * w.v;
          emit(p, nrm, d);
        }
      continue;
    }
    if (w.type == WallType::Profile) {
      // Rows along the surface at path spacing close to dx, offset by d along the inward normal; staggered.
      const double S = w.profile.length();
      const int ns = intervals(S, c.dx), ny = intervals(w.width, c.dx);
      const double st = (k % 2) ? 0.5 : 0.0;
      const int less = (k % 2) ? 1 : 0;
      for (int i = 0; i <= ns - less; ++i) {
        const double s = S * (i + st) / ns;
        const Vec3 n = w.profile.normal(s);
        const Vec3 q = w.profile.point(s) - d * n;
        for (int j = 0; j <= ny - less; ++j) emit(Vec3{q.x, -0.5 * w.width + w.width * (j + st) / ny, q.z}, n, d);
      }
      continue;
    }
    if (w.type == WallType::Cylinder) {
      // Rings of radius R - d, heights from the base up; odd rows turned by half a step (staggered).
      const double r = w.radius - d;
      if (r < 0.25 * c.dx) {
        if (k == 0 || r > -0.25 * c.dx) {  // a thin stake: one column of particles on its axis
          const int nz = intervals(w.height, c.dx);
          for (int j = 0; j <= nz; ++j) emit(w.base + Vec3{0, 0, w.height * j / nz}, Vec3{1, 0, 0}, w.radius);
        }
        break;
      }
      const int na = std::max(3, static_cast<int>(std::lround(2 * M_PI * r / c.dx)));
      const int nz = intervals(w.height, c.dx);
      const double st = (k % 2) ? 0.5 : 0.0;
      for (int j = 0; j <= nz - (k % 2); ++j)
        for (int a = 0; a < na; ++a) {
          const double ang = 2 * M_PI * (a + st) / na;
          const Vec3 n{std::cos(ang), std::sin(ang), 0};
          emit(w.base + Vec3{r * n.x, r * n.y, w.height * (j + st) / nz}, n, d);
        }
      continue;
    }
    // Boxes: row k lies on the box grown (tank) or shrunk (solid) by d. Growing by a further dx/2 per row
    // shifts the nodes by dx/2 along the wall, which is the stagger.
    const double grow = w.type == WallType::Tank ? d : -d;
    Box B{w.box.min - Vec3{grow, grow, c.dim == 3 ? grow : 0}, w.box.max + Vec3{grow, grow, c.dim == 3 ? grow : 0}};
    bool degenerate = false;
    for (int a = 0; a < c.dim; ++a)
      if (B.max[a] < B.min[a]) { degenerate = true; }
    if (degenerate) break;  // a solid thinner than this row: the outer rows already close it
    const double inward = w.type == WallType::Tank ? 1.0 : -1.0;  // the fluid side of a face at min
    for (int a = 0; a < c.dim; ++a) {
      Vec3 n{};
      n[a] = inward;
      face_points(B, a, B.min[a], c, [&](const Vec3& p) { emit(p, n, d); });
      const bool open = w.type == WallType::Tank && w.open_top && a == up_axis(c.dim);
      if (!open && B.max[a] > B.min[a]) face_points(B, a, B.max[a], c, [&](const Vec3& p) { emit(p, -n, d); });
    }
  }
}

struct PointKey {
  long long a, b, c;
  bool operator==(const PointKey&) const = default;
};
struct PointKeyHash {
  std::size_t operator()(const PointKey& k) const {
    return std::hash<long long>()(k.a * 73856093LL ^ k.b * 19349663LL ^ k.c * 83492791LL);
  }
};

double hydrostatic_density(const SolverConfig& c, double depth) {
  if (depth <= 0) return c.rho0;
  const double p = c.rho0 * c.g_magnitude() * depth;
  return c.rho0 * std::pow(1.0 + p / c.tait_B(), 1.0 / c.gamma);  // inverse of eq 29
}

Vec3 up_vector(const SolverConfig& c) {
  const double g = c.g_magnitude();
  return g > 0 ? c.gravity * (-1.0 / g) : Vec3{};
}

}  // namespace

LatticeFill lattice_fill(const FluidBlock& b, double dx, int dim) {
  SolverConfig c;
  c.dx = dx;
  c.dim = dim;
  LatticeFill f;
  const double pad = b.nodes ? 0.5 * dx : 0.0;  // a node sits on the face; its cell reaches dx/2 beyond
  for (int a = 0; a < dim; ++a) {
    f.n[a] = block_axis_points(b, c, a);
    f.lo[a] = b.box.min[a] - pad;
  }
  return f;
}

ParticleCounts count_particles(const SolverConfig& cfg, const Geometry& geo, std::size_t limit) {
  ParticleCounts n;
  // A block's points are a lattice: counted, not walked.
  for (const auto& b : geo.blocks) {
    double m = 1;  // (in double: a tiny dx on a large block overflows any integer)
    for (int a = 0; a < cfg.dim; ++a) m *= static_cast<double>(block_axis_points(b, cfg, a));
    const double total = static_cast<double>(n.fluid) + m;
    if (total > static_cast<double>(limit)) {
      n.fluid = static_cast<std::size_t>(std::min(total, 1e18));
      n.over_limit = true;
      return n;
    }
    n.fluid += static_cast<std::size_t>(m);
  }
  // Wall points are walked (rows of neighbouring walls coincide and are made once) until the limit.
  struct OverLimit {};
  std::unordered_set<PointKey, PointKeyHash> seen;
  const double q = 1e-3 * cfg.dx;
  try {
    for (const auto& w : geo.walls)
      wall_points(w, cfg, geo.boundary_layers, geo.boundary_layer_spacing, [&](const Vec3& p, const Vec3&, double) {
        if (seen.insert({std::llround(p.x / q), std::llround(p.y / q), std::llround(p.z / q)}).second &&
            ++n.boundary + n.fluid > limit)
          throw OverLimit{};
      });
  } catch (const OverLimit&) {
    n.over_limit = true;
  }
  return n;
}

Particles build_particles(const SolverConfig& cfg, const Geometry& geo) {
  Particles P;
  const double m = cfg.particle_mass();
  const Vec3 up = up_vector(cfg);
  std::vector<double> surface;  // per fluid particle: up-coordinate of its block's top face, m
  for (const auto& b : geo.blocks) {
    double top = -1e300;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 p{(corner & 1) ? b.box.max.x : b.box.min.x, (corner & 2) ? b.box.max.y : b.box.min.y,
                   (corner & 4) ? b.box.max.z : b.box.min.z};
      top = std::max(top, dot(up, p));
    }
    block_points(b, cfg, [&](const Vec3& p) {
      const double rho = b.hydrostatic ? hydrostatic_density(cfg, top - dot(up, p)) : cfg.rho0;
      P.add(p, b.velocity, rho, m, Kind::Fluid);
      surface.push_back(b.hydrostatic ? top : -1e300);
    });
  }
  const std::size_t nf = P.size();
  {
    std::unordered_set<PointKey, PointKeyHash> seen;  // (freed before the search below: 20 MB at 10^6)
    const double q = 1e-3 * cfg.dx;
    for (const auto& w : geo.walls)
      wall_points(w, cfg, geo.boundary_layers, geo.boundary_layer_spacing, [&](const Vec3& p, const Vec3& n, double d) {
        if (seen.insert({std::llround(p.x / q), std::llround(p.y / q), std::llround(p.z / q)}).second) {
          P.add(p, Vec3{}, cfg.rho0, m, w.kind);
          P.wall_normal.back() = n;
          P.wall_depth.back() = d;
        }
      });
  }
  if (nf == 0 || nf == P.size()) return P;

  // Boundary particles within reach of fluid start at the hydrostatic density under the highest fluid
  // surface they see, so the wall already carries the fluid's weight at t = 0.
  Box grid = cfg.domain;
  NeighborhoodSearch ns(2.0 * cfg.h(), grid, {false, false, false}, cfg.dim);
  // Only the walls in reach of fluid (mark_reachable: a fluid point in the 3^dim cells around) are binned
  // and searched, and only they get a list; the fluid is binned as their candidates and gets none. The list
  // is then those walls' partners, wall or fluid, and the fluid's are picked out (fluid comes first in P).
  // The search used to list the fluid's rows too, to take the walls' lists as their transpose: at 10^6
  // particles 94 10^6 entries, 376 MB, most of the peak memory of a run (docs/performance-log.md, session 19);
  // searching every wall listed every wall-wall pair (8.4 10^6 entries, 34 MB, on the Kato flume).
  std::vector<std::uint8_t> fluid(P.size(), 0), binned, wanted(P.size(), 0);
  std::fill(fluid.begin(), fluid.begin() + static_cast<std::ptrdiff_t>(nf), 1);
  ns.update(P.x);
  ns.mark_reachable(P.x, fluid, binned);
  for (std::size_t i = nf; i < P.size(); ++i) wanted[i] = binned[i];
  ns.update(P.x, &binned);
  NeighborList nl;
  ns.set_keep_limit(0);  // (a one-off search on one thread: not worth the buffer)
  ns.find_neighbors(P.x, nl, 1, &wanted);
  for (std::size_t i = nf; i < P.size(); ++i) {
    double s = -1e300;
    for (auto k = nl.offset[i]; k < nl.offset[i + 1]; ++k)
      if (nl.index[k] < nf) s = std::max(s, surface[nl.index[k]]);
    if (s > -1e299) P.rho[i] = hydrostatic_density(cfg, s - dot(up, P.x[i]));
  }
  return P;
}

}  // namespace snowsph
