// Implicit (backward-Euler) viscosity, after Weiler, Koschier, Brand & Bender (2018) in spirit: each step
// solves (I - dt A) v* = v, A being the SPH viscous operator with per-particle viscosities, so that the
// time step is set by the sound speed and the forces alone, however stiff mu_eq is.
//
// A is the Morris, Fox & Zhu (1997) operator (their eq 30):
//   (A v)_i = sum_j m_j (mu_i + mu_j) / (rho_i rho_j) * (r_ij . grad_i W_ij) / (r_ij^2 + 0.01 h^2) * (v_i - v_j)
// Multiplying row i by m_i makes the system symmetric positive definite, so preconditioned conjugate
// gradients applies (matrix-free: the pair coefficients are stored along the neighbour list). The three
// velocity components are independent scalar systems with the same matrix and are solved side by side.
// Wall particles carry Morris' no-slip velocity v_b = -(d_b/d_i) v_i (physics::no_slip_ratio), which only
// adds (1 + d_b/d_i) c_ib to the diagonal, so the system stays symmetric; a wall particle's viscosity is taken
// as the fluid particle's, so the pair coefficient is 2 mu_i.
#pragma once
#include <cstdint>
#include <vector>

#include "snowsph/kernel.hpp"
#include "snowsph/neighbor_search.hpp"
#include "snowsph/particles.hpp"

namespace snowsph {

struct ViscousSolveStats {
  int iterations = 0;
  double residual = 0;   // final max over components of |r_c| / |r0_c|, r0 the starting residual (see solve)
  bool converged = true;
};

// jacobi: z = D^-1 r (parallel). sgs: symmetric Gauss-Seidel, z = (D+U)^-1 D (D+L)^-1 r, one forward and one
// backward sweep along the particle order (serial; no set-up, so nothing to amortise or rebuild).
enum class Preconditioner { Jacobi, SymmetricGaussSeidel };

class ImplicitViscositySolver {
 public:
  explicit ImplicitViscositySolver(Preconditioner pc = Preconditioner::Jacobi) : pc_(pc) {}
  void set_preconditioner(Preconditioner pc) { pc_ = pc; }
  // Solves for the fluid velocities in v (in: right-hand side, the velocities after the explicit step; out:
  // the solution). Converged when every component's residual norm has fallen to tol times the largest starting
  // one; warm-started from v, the starting residual is the step's viscous impulse dt L v, so the impulse is
  // resolved to relative accuracy tol (floored at 1e-14 |M v|, so a fluid at rest needs no work).
  ViscousSolveStats solve(const Particles& P, const NeighborList& nl, const NeighborhoodSearch& search,
                          const CubicSplineKernel& kernel, const std::vector<double>& mu,
                          const std::vector<double>& rho_eff, double dt, double tol, int max_iter, int threads,
                          const std::vector<std::uint32_t>& fluid, std::vector<Vec3>& v);  // fluid: their indices

 private:
  void apply(const Particles& P, const NeighborList& nl, const std::vector<Vec3>& x, std::vector<Vec3>& out,
             int threads) const;
  void precondition(const Particles& P, const NeighborList& nl, int threads);  // z_ = M^-1 r_
  Preconditioner pc_;
  const std::vector<std::uint32_t>* fluid_ = nullptr;  // the fluid indices of the current solve
  std::vector<double> coef_, diag_;
  std::vector<Vec3> b_, r_, z_, p_, q_;
};

}  // namespace snowsph
