// Material modules: the equivalent viscosity mu_eq of a particle from its shear rate and pressure.
// Each is a plain function named for what it is and whom it follows; the scene picks one by name.
// Equation numbers: Abdelrazek, Kimura & Shimizu (2014).
#pragma once
#include <algorithm>
#include <cmath>

#include "snowsph/vec.hpp"

namespace snowsph::rheology {

// Shear rate from the (deviatoric) strain-rate tensor eps_ab = dv_a/dx_b + dv_b/dx_a (eq 6-7):
// gamma_dot = sqrt(eps:eps / 2). For simple shear u_x(y) this is |du_x/dy|.
inline double shear_rate(const Sym3& eps) { return std::sqrt(0.5 * eps.contract()); }

// Bingham fluid with a Mohr-Coulomb yield stress, regularised after Papanastasiou (1987):
//   tau_y  = c + max(P, 0) tan(phi)                              (eq 9)
//   mu_eq  = mu_B + tau_y (1 - exp(-m gamma_dot)) / gamma_dot     (eq 10-11)
// As gamma_dot -> 0, mu_eq -> mu_B + tau_y m; for m gamma_dot < 1e-4 the series
// (1 - e^-x)/x = 1 - x/2 + x^2/6 - ... is used, so there is no 0/0 and no cancellation.
struct BinghamMohrCoulomb {
  double cohesion = 0;            // c, Pa
  double tan_phi = 0;             // tan of the internal friction angle, -
  double plastic_viscosity = 0;   // mu_B, Pa s
  double m = 1000;                // stress-growth exponent, s

  double yield_stress(double pressure) const { return cohesion + std::max(pressure, 0.0) * tan_phi; }

  double viscosity(double gamma_dot, double pressure) const {
    const double ty = yield_stress(pressure);
    const double x = m * gamma_dot;
    const double f = x < 1e-4 ? m * (1.0 - 0.5 * x + x * x / 6.0) : -std::expm1(-x) / gamma_dot;
    return plastic_viscosity + ty * f;
  }
};

}  // namespace snowsph::rheology
