#include "snowsph/implicit_viscosity.hpp"

#include <algorithm>
#include <cmath>

#include "snowsph/physics.hpp"

namespace snowsph {

// out = (M + dt L) x over fluid particles: m_i x_i + sum_j c_ij (x_i - x_j), x_j = 0 for walls.
void ImplicitViscositySolver::apply(const Particles& P, const NeighborList& nl, const std::vector<Vec3>& x,
                                    std::vector<Vec3>& out, int threads) const {
  const std::size_t nf = fluid_->size();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t f = 0; f < nf; ++f) {
    const std::size_t i = (*fluid_)[f];
    Vec3 s = diag_[i] * x[i];
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const std::uint32_t j = nl.index[k];
      if (P.is_fluid(j)) s -= coef_[k] * x[j];
    }
    out[i] = s;
  }
}

void ImplicitViscositySolver::precondition(const Particles& P, const NeighborList& nl, int threads) {
  const std::size_t n = P.size(), nf = fluid_->size();
  if (pc_ == Preconditioner::Jacobi) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t i = (*fluid_)[f];
      z_[i] = r_[i] * (1.0 / diag_[i]);
    }
    return;
  }
  // Forward sweep (D + L) y = r, then backward (D + U) z = D y; off-diagonal entries are -c_ij.
  for (std::size_t i = 0; i < n; ++i) {
    if (!P.is_fluid(i)) { z_[i] = Vec3{}; continue; }
    Vec3 s = r_[i];
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const std::uint32_t j = nl.index[k];
      if (j < i && P.is_fluid(j)) s += coef_[k] * z_[j];
    }
    z_[i] = s * (1.0 / diag_[i]);
  }
  for (std::size_t i = n; i-- > 0;) {
    if (!P.is_fluid(i)) continue;
    Vec3 s{};
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const std::uint32_t j = nl.index[k];
      if (j > i && P.is_fluid(j)) s += coef_[k] * z_[j];
    }
    z_[i] += s * (1.0 / diag_[i]);
  }
}

ViscousSolveStats ImplicitViscositySolver::solve(const Particles& P, const NeighborList& nl,
                                                 const NeighborhoodSearch& search, const CubicSplineKernel& kernel,
                                                 const std::vector<double>& mu, const std::vector<double>& rho_eff,
                                                 double dt, double tol, int max_iter, int threads,
                                                 const std::vector<std::uint32_t>& fluid, std::vector<Vec3>& v) {
  // Every vector is indexed by particle, but only fluid entries are touched (walls hold no unknowns), so
  // the work is proportional to the fluid however many boundary particles there are.
  const std::size_t n = P.size(), nf = fluid.size();
  fluid_ = &fluid;
  coef_.assign(nl.index.size(), 0.0);
  diag_.assign(n, 0.0);
  b_.assign(n, Vec3{}); r_.assign(n, Vec3{}); z_.assign(n, Vec3{}); p_.assign(n, Vec3{}); q_.assign(n, Vec3{});
  const double h = kernel.h(), eta2 = 0.01 * h * h;
  const double support2 = 4.0 * h * h;

  // Pair coefficients c_ij = dt m_i m_j (mu_i + mu_j) / (rho_i rho_j) |r . grad W| / (r^2 + eta^2) and the
  // diagonal m_i + sum_j c_ij; the right-hand side b = M v.
  double scale2 = 0;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : scale2)
  for (std::size_t f = 0; f < nf; ++f) {
    const std::size_t i = fluid[f];
    double d = P.mass[i];
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const std::uint32_t j = nl.index[k];
      const Vec3 rij = search.displacement(P.x[i], P.x[j]);
      const double r2 = dot(rij, rij);
      if (r2 >= support2) continue;
      const double mu_j = P.is_fluid(j) ? mu[j] : mu[i];
      const double c = dt * P.mass[i] * P.mass[j] * (mu[i] + mu_j) / (rho_eff[i] * rho_eff[j]) *
                       (-kernel.F(std::sqrt(r2)) * r2) / (r2 + eta2);
      coef_[k] = c;
      d += P.is_fluid(j) ? c : c * (1.0 + physics::no_slip_ratio(P.wall_normal[j], P.wall_depth[j], rij));
    }
    diag_[i] = d;
    b_[i] = P.mass[i] * v[i];
    scale2 += dot(b_[i], b_[i]);
  }
  ViscousSolveStats st;
  const double scale = std::sqrt(scale2);
  if (!(scale > 0)) return st;  // nothing moves: v* = 0 = v

  // Preconditioned CG, one scalar system per component, warm-started from v itself.
  apply(P, nl, v, q_, threads);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t f = 0; f < nf; ++f) { const std::size_t i = fluid[f]; r_[i] = b_[i] - q_[i]; }
  precondition(P, nl, threads);
  double rz[3] = {0, 0, 0}, rr[3] = {0, 0, 0};
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : rz[:3], rr[:3])
  for (std::size_t f = 0; f < nf; ++f) {
    const std::size_t i = fluid[f];
    p_[i] = z_[i];
    for (int c = 0; c < 3; ++c) { rz[c] += r_[i][c] * z_[i][c]; rr[c] += r_[i][c] * r_[i][c]; }
  }
  auto worst = [&](const double* a) { return std::sqrt(std::max({a[0], a[1], a[2]})); };
  // Converged when the residual has fallen to tol of its starting value. Started from the explicit velocities,
  // the starting residual is the step's viscous impulse itself (dt L v), so the criterion resolves that
  // impulse to relative accuracy tol however small it is next to the momentum M v (a tolerance relative to
  // M v let fast-sliding snow skip its basal friction: the impulse per step was below it). The floor at
  // 1e-14 |M v| stops a solve whose impulse is at rounding level.
  const double r0 = worst(rr);
  const double target = std::max(tol * r0, 1e-14 * scale);
  while (worst(rr) > target && st.iterations < max_iter) {
    apply(P, nl, p_, q_, threads);
    double pq[3] = {0, 0, 0};
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : pq[:3])
    for (std::size_t f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) pq[c] += p_[fluid[f]][c] * q_[fluid[f]][c];
    double alpha[3];
    for (int c = 0; c < 3; ++c) alpha[c] = pq[c] > 0 ? rz[c] / pq[c] : 0.0;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t i = fluid[f];
      for (int c = 0; c < 3; ++c) {
        v[i][c] += alpha[c] * p_[i][c];
        r_[i][c] -= alpha[c] * q_[i][c];
      }
    }
    precondition(P, nl, threads);
    double rz_new[3] = {0, 0, 0}, rr_new[3] = {0, 0, 0};
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : rz_new[:3], rr_new[:3])
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t i = fluid[f];
      for (int c = 0; c < 3; ++c) { rz_new[c] += r_[i][c] * z_[i][c]; rr_new[c] += r_[i][c] * r_[i][c]; }
    }
    double beta[3];
    for (int c = 0; c < 3; ++c) beta[c] = rz[c] > 0 ? rz_new[c] / rz[c] : 0.0;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t i = fluid[f];
      for (int c = 0; c < 3; ++c) p_[i][c] = z_[i][c] + beta[c] * p_[i][c];
    }
    for (int c = 0; c < 3; ++c) { rz[c] = rz_new[c]; rr[c] = rr_new[c]; }
    ++st.iterations;
  }
  st.residual = r0 > 0 ? worst(rr) / r0 : 0.0;
  st.converged = worst(rr) <= target && std::isfinite(st.residual);
  return st;
}

}  // namespace snowsph
