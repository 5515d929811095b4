// Monaghan's cubic spline kernel, Abdelrazek, Kimura & Shimizu (2014) eq 16-17:
//   W = alpha_d (2/3 - R^2 + R^3/2)   0 <= R < 1
//   W = alpha_d (2 - R)^3 / 6         1 <= R < 2,   R = r/h, support radius 2h
// alpha_d = 15/(7 pi h^2) in 2-D, 3/(2 pi h^3) in 3-D.
// A small value object: each simulation owns its own (no statics), so runs with different h coexist.
#pragma once
#include <numbers>

namespace snowsph {

class CubicSplineKernel {
 public:
  CubicSplineKernel() = default;
  CubicSplineKernel(double h, int dim)
      : h_(h), inv_h_(1.0 / h),
        alpha_(dim == 2 ? 15.0 / (7.0 * std::numbers::pi * h * h) : 3.0 / (2.0 * std::numbers::pi * h * h * h)) {}

  double h() const { return h_; }
  double support() const { return 2.0 * h_; }
  double alpha() const { return alpha_; }  // alpha_d, 1/m^dim

  double W(double r) const {
    const double R = r * inv_h_;
    if (R < 1.0) return alpha_ * (2.0 / 3.0 - R * R + 0.5 * R * R * R);
    if (R < 2.0) { const double q = 2.0 - R; return alpha_ * q * q * q / 6.0; }
    return 0.0;
  }

  // dW/dr divided by r, so that grad_i W_ij = F(r) * (x_i - x_j). Finite at r -> 0 (the kernel is flat there,
  // F -> -2 alpha / h^2) so coincident particles exert no force and produce no NaN.
  double F(double r) const {
    const double R = r * inv_h_;
    if (R < 1.0) return alpha_ * inv_h_ * inv_h_ * (-2.0 + 1.5 * R);
    if (R < 2.0) { const double q = 2.0 - R; return R > 0 ? -alpha_ * inv_h_ * q * q / (2.0 * r) : 0.0; }
    return 0.0;
  }

 private:
  double h_ = 1, inv_h_ = 1, alpha_ = 0;
};

}  // namespace snowsph
