// Physics terms as plain functions of one particle or one pair, so the loops in simulation.cpp read as the
// paper's sums. Equation numbers: Abdelrazek, Kimura & Shimizu (2014), J. JSCE Ser. A2 70(2) I_681-I_690.
#pragma once

#include <algorithm>
#include <cmath>

#include "snowsph/vec.hpp"

namespace snowsph::physics {

// Tait equation of state, eq 29-30: P = B ((rho/rho0)^gamma - 1), B = c0^2 rho0 / gamma.
inline double tait_pressure(double rho, double rho0, double B, double gamma) {
  const double q = rho / rho0;
  // gamma = 7 is the usual case: integer power by multiplication (std::pow is the step's single dearest call).
  const double qg = gamma == 7.0 ? (q * q * q) * (q * q * q) * q : std::pow(q, gamma);
  return B * (qg - 1.0);
}

// Monaghan (2000, "SPH without a tensile instability", J. Comput. Phys. 159) artificial stress against the
// tensile instability, in its isotropic form (the stress is a pressure, sigma = -p I): each particle in tension contributes
// R = epsilon |p| / rho^2, and the pair adds (R_i + R_j) f^n to P_i/rho_i^2 + P_j/rho_j^2, f = W(r)/W(dx),
// n = 4, so the repulsion acts only between particles closer than about dx. pr2 = p/rho^2 of each particle;
// w_ratio = W(r_ij)/W(dx). Zero when neither is in tension or epsilon = 0.
inline double artificial_stress(double epsilon, double pr2_i, double pr2_j, double w_ratio) {
  const double f2 = w_ratio * w_ratio;
  return epsilon * (std::max(-pr2_i, 0.0) + std::max(-pr2_j, 0.0)) * (f2 * f2);
}

// Monaghan artificial viscosity Pi_ij, eq 31-34. vij = v_i - v_j, rij = x_i - x_j; c_mean, rho_mean are the
// pair means. Acts only on approaching pairs (v.r < 0).
inline double artificial_viscosity(const Vec3& vij, const Vec3& rij, double r2, double h, double c_mean,
                                   double rho_mean, double alpha, double beta, double epsilon) {
  const double vr = dot(vij, rij);
  if (vr >= 0) return 0.0;
  const double mu = h * vr / (r2 + epsilon * h * h);
  return (-alpha * c_mean * mu + beta * mu * mu) / rho_mean;
}

// Deviatoric strain-rate tensor from a velocity gradient G_ab = dv_a/dx_b (eq 26-28):
// eps_ab = G_ab + G_ba - (2/dim) (div v) delta_ab. The trace is removed so that the viscous stress resists
// shear only; compression is the equation of state's business (weakly compressible flow).
inline Sym3 deviatoric_strain_rate(const double G[3][3], int dim) {
  const double div = G[0][0] + G[1][1] + (dim == 3 ? G[2][2] : 0.0);
  const double iso = 2.0 * div / dim;
  Sym3 e;
  e.xx = 2.0 * G[0][0] - iso;
  e.yy = 2.0 * G[1][1] - iso;
  e.zz = dim == 3 ? 2.0 * G[2][2] - iso : 0.0;
  e.xy = G[0][1] + G[1][0];
  e.xz = G[0][2] + G[2][0];
  e.yz = G[1][2] + G[2][1];
  return e;
}

// No-slip for the viscous terms, Morris, Fox & Zhu (1997) section 3.3: a wall particle b seen from fluid
// particle i carries the artificial velocity v_b = -(d_b / d_i) v_i (wall velocity 0), d_b its depth behind
// the wall face and d_i the fluid particle's height above it, so the pair's velocity difference is
// beta v_i = (1 + d_b/d_i) v_i and the profile extrapolates to zero at the face. For fluid close to the wall
// the ratio d_b/d_i is capped at ratio_max (Material::no_slip_ratio_max()): 1.5 by default (beta <= 2.5);
// 0.5 is Morris et al.'s own cap, beta = min(1.5, 1 + d_b/d_i), which with the first fluid row dx/2 above the
// face and the first wall row dx/2 below it holds nearly every wall pair of the first rows at 1.5, below the
// linear extrapolation's 2 (config.hpp WallNoSlip; docs/validation.md "The walls' no-slip factor").
// d = x_i - x_b.
inline double no_slip_ratio(const Vec3& n_b, double depth_b, const Vec3& d, double ratio_max) {
  const double d_i = dot(n_b, d) - depth_b;  // height of i above the face
  return d_i > depth_b / ratio_max ? depth_b / d_i : ratio_max;
}

}  // namespace snowsph::physics
