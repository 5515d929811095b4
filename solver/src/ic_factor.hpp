// The incomplete-Cholesky factor of ImplicitViscositySolver (internal to the library): its type, shared by
// implicit_viscosity.cpp (the solve) and implicit_viscosity_ic.cpp (building and applying it), so that Eigen
// stays out of the public header.
#pragma once
// GCC 12 warns (-Wmaybe-uninitialized) inside Eigen's vectorised sqrt in IncompleteCholesky: a false positive
// in the library's code, silenced for its headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/SparseCore>
#pragma GCC diagnostic pop
#include <cstddef>
#include <cstdint>
#include <vector>

#include "snowsph/implicit_viscosity.hpp"

namespace snowsph {

// Incomplete Cholesky factor of each block, stored as compressed columns of L without the diagonal (kept
// inverted apart), so the triangular solves read each column once for all three velocity components.
struct ImplicitViscositySolver::Factor {
  struct Block {
    std::size_t begin = 0, end = 0;  // unknowns [begin, end) in fluid order
    std::vector<int> col;            // column j's off-diagonal entries are row[col[j]] .. row[col[j+1]-1]
    std::vector<int> row;
    std::vector<double> val, inv_diag;
  };
  std::vector<Block> blocks;
  std::vector<double> s;    // Eigen's scaling S per unknown (of the unit-diagonal matrix)
  std::vector<double> w;    // W = S D^-1/2 with the current diagonal
  std::vector<Vec3> y;      // work, per unknown
  std::vector<std::vector<Eigen::Triplet<double>>> triplets;  // per block, kept for the next factorisation
  std::vector<std::int32_t> unknown;
  std::uint64_t numbering = 0;
  std::size_t unknowns = 0, particles = 0;
  int solves = 0;             // solves preconditioned with this factor
  int first_iterations = 0;   // iterations of the first of them
  bool stale = false, ok = false;
};

}  // namespace snowsph
