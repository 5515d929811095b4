// The rates in one walk of the neighbour list, for every run whose momentum equation does not wait for the
// viscous stress: inviscid fluid, and the implicit treatment (its viscous term is solved after the step,
// implicit_viscosity.cpp). The two-pass evaluate() in rates.cpp remains for the explicit viscous forms,
// whose force needs every neighbour's stress first.
//
// Why a second version of the same sums: the pair loop is most of a step (docs/performance.md). One walk
// instead of two saves the second distance, kernel gradient and gather of each pair; and the loops below are
// written branch-free (selects, not ifs) over plain arrays so that `omp simd` turns them into AVX-512 code
// (8 pairs at a time). The partners' fields are first copied, a row at a time, from their records into
// consecutive arrays (partner_loads.hpp): gathering them field by field cost more than the arithmetic. The
// sums are reordered by the vector lanes, so results differ from the two-pass loop at rounding level only;
// they still do not depend on the thread count (each particle's sum is one thread's, in list order within
// the lanes).
//
// Equations (Abdelrazek, Kimura & Shimizu 2014): continuity eq 24, momentum eq 25 with Monaghan's artificial
// viscosity eq 31-34, the velocity gradient eq 26-28 with Morris et al.'s (1997) no-slip wall velocity;
// density diffusion after Fourtakas et al. (2019) eq 9.
#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

#include "snowsph/implicit_viscosity.hpp"
#include "snowsph/physics.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

namespace {

// x_i - x_j on one axis, with the minimum image on a periodic axis of length L (L = 0: not periodic).
template <bool Periodic>
inline double axis_delta(double a, double b, double L) {
  double d = a - b;
  if constexpr (Periodic) d -= L * std::nearbyint(d / (L > 0 ? L : 1.0)) * (L > 0);
  return d;
}

}  // namespace

template <bool Periodic>
void Simulation::evaluate_fused(bool viscous) {
  const auto& x = P_.x; const auto& v = P_.v;
  const double* rs = P_.rho.data(); const double* ms = P_.mass.data(); const double* re = rho_eff_.data();
  const double* pr2 = p_rho2_.data(); const double* ff = fluid_f_.data();
  const double* rec = records_.data()->v;  // evaluate() wrote them for this state
  const bool scan = cfg_.neighbors == NeighborStorage::CellScan;  // no list: each particle's partners found now
  const std::uint32_t* off = nl_.offset.data(); const std::uint32_t* list = nl_.index.data();
  // Each thread's row scratch holds the longest row (the scan's buffer, or the list's longest row of this build).
  if (scratch_build_ != list_builds_ || scan || row_scratch_.size() != static_cast<std::size_t>(threads_)) {
    std::size_t longest = 0;
    if (scan) longest = scan_.capacity();
    else
      for (const std::uint32_t i : active_) longest = std::max<std::size_t>(longest, off[i + 1] - off[i]);
    scratch_stride_ = detail::scratch_stride(longest);
    row_scratch_.resize(static_cast<std::size_t>(threads_));
    // 16 fields of stride doubles, 8 per Record
    for (auto& buf : row_scratch_) buf.resize(2 * scratch_stride_);
    scratch_build_ = list_builds_;
  }
  const std::size_t st = scratch_stride_;
  const Vec3 L = search_.periods();

  const double h = kernel_.h(), inv_h = 1.0 / h, alpha = kernel_.alpha();
  const double a_in = alpha * inv_h * inv_h;  // F = a_in (-2 + 1.5 R) for R < 1 (kernel.hpp)
  const double a_out = alpha * inv_h;          // F = -a_out (2 - R)^2 / (2 r) for 1 <= R < 2
  const double rho0 = cfg_.rho0;
  const double delta = cfg_.density_diffusion.delta;
  const double dd_coef = 2.0 * delta * h * c0_;  // 2 delta h c0, Fourtakas et al. (2019) eq 9
  const double eta2 = 0.01 * h * h;
  const double g_mag = cfg_.g_magnitude();
  const Vec3 up = g_mag > 0 ? cfg_.gravity * (-1.0 / g_mag) : Vec3{};
  const double rhoH_coef = rho0 * g_mag / (c0_ * c0_);
  const auto& av = cfg_.art_visc;
  const double av_a = av.alpha * c0_, av_b = av.beta, av_eps = av.epsilon * h * h;
  const Vec3 g = cfg_.gravity;
  const double mu_newton = cfg_.material.viscosity;
  const bool bingham = cfg_.material.model == MaterialModel::BinghamMohrCoulomb;
  const rheology::BinghamMohrCoulomb& bmc = cfg_.material.bingham;
  const int dim = cfg_.dim;
  constexpr double beta_max = 1.5;  // physics::no_slip_ratio
  double mu_max = viscous && !bingham ? mu_newton : 0.0;
  // The viscous (half-step) evaluation also leaves each fluid row's pair weights for the implicit solve
  // (implicit_viscosity.hpp): it has every factor of them at hand, and the solve's own assembly at x^{n+1}
  // cost as much as this whole pass (docs/performance.md). The list is the Verlet list here: cell_scan is
  // refused with viscosity.
  if (viscous) pair_w_.resize(nl_.index.size());
  double* pair_w = pair_w_.data();

  // Branch-free kernel gradient F(r) = (dW/dr)/r (kernel.hpp): both pieces computed, one selected. Under GCC's
  // default -ftrapping-math a division inside a conditional arm stops the loop from vectorising.
  const auto kernel_F = [=](double R, double r) {
    const double q = std::max(2.0 - R, 0.0);
    const double inner = a_in * (-2.0 + 1.5 * R);
    const double outer = -a_out * q * q / (2.0 * std::max(r, h));
    return R < 1.0 ? inner : outer;
  };
  const std::size_t na = active_.size();
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 256) reduction(max : mu_max)
  for (std::size_t a = 0; a < na; ++a) {
    const std::size_t i = active_[a];
    const double xi = x[i].x, yi = x[i].y, zi = x[i].z;
    const double vxi = v[i].x, vyi = v[i].y, vzi = v[i].z;
    // The partners: idx[k0 .. k1) of the list, or of this thread's buffer filled by the scan (walls: fluid only).
    const std::uint32_t* idx = list;
    std::uint32_t k0 = 0, k1 = 0;
    if (scan) {
      std::uint32_t* buf = scan_buf_[static_cast<std::size_t>(omp_get_thread_num())].data();
      k1 = static_cast<std::uint32_t>(scan_.neighbors(i, x[i], ff[i] == 0.0, buf));
      idx = buf;
    } else {
      k0 = off[i]; k1 = off[i + 1];
    }
    // The row's partners, field by field: S[c * st + q] for partner idx[k0 + q].
    const std::uint32_t n_row = k1 - k0;
    double* S = row_scratch_[static_cast<std::size_t>(omp_get_thread_num())].data()->v;
    detail::gather_records(rec, 2 * detail::kRecord, idx + k0, n_row, S, st);
    const double* __restrict sx = S;
    const double* __restrict sy = S + st;
    const double* __restrict sz = S + 2 * st;
    const double* __restrict svx = S + 3 * st;
    const double* __restrict svy = S + 4 * st;
    const double* __restrict svz = S + 5 * st;
    const double* __restrict sm = S + 6 * st;
    if (ff[i] == 0.0) {
      // A boundary particle: continuity only (eq 24); its partners are all fluid.
      double drho = 0;
#pragma omp simd reduction(+ : drho)
      for (std::uint32_t q = 0; q < n_row; ++q) {
        const double dx = axis_delta<Periodic>(xi, sx[q], L.x), dy = axis_delta<Periodic>(yi, sy[q], L.y),
                     dz = axis_delta<Periodic>(zi, sz[q], L.z);
        const double r2 = dx * dx + dy * dy + dz * dz, r = std::sqrt(r2), R = r * inv_h;
        const double F = kernel_F(R, r);
        drho += sm[q] * F * ((vxi - svx[q]) * dx + (vyi - svy[q]) * dy + (vzi - svz[q]) * dz);
      }
      drho_[i] = drho;
      acc_[i] = Vec3{};
      continue;
    }
    detail::gather_records(rec + detail::kRecord, 2 * detail::kRecord, idx + k0, n_row, S + 8 * st, st);
    const double* __restrict sf = S + 7 * st;
    const double* __restrict sre = S + 8 * st;
    const double* __restrict srho = S + 9 * st;
    const double* __restrict spr2 = S + 10 * st;
    const double* __restrict snx = S + 11 * st;
    const double* __restrict sny = S + 12 * st;
    const double* __restrict snz = S + 13 * st;
    const double* __restrict sdepth = S + 14 * st;
    const double* __restrict svol_raw = S + 15 * st;
    const double rhoi = rs[i], pr2i = pr2[i];
    // Pair q's share of continuity, density diffusion and momentum (eq 24, 25, 31-34), and the pair data the
    // velocity gradient reuses. Inlined into the vector loops below.
    struct PairTerms {
      double dx, dy, dz, r2, inv_e, F, gx, gy, gz, vx, vy, vz, mj, rej, fj, drho, diffusion, ax, ay, az;
    };
    const auto pair_terms = [&](std::uint32_t q) {
      PairTerms t;
      t.dx = axis_delta<Periodic>(xi, sx[q], L.x);
      t.dy = axis_delta<Periodic>(yi, sy[q], L.y);
      t.dz = axis_delta<Periodic>(zi, sz[q], L.z);
      const double r2 = t.dx * t.dx + t.dy * t.dy + t.dz * t.dz, r = std::sqrt(r2), R = r * inv_h;
      const double F = kernel_F(R, r);
      t.r2 = r2; t.F = F;
      t.gx = F * t.dx; t.gy = F * t.dy; t.gz = F * t.dz;
      t.vx = vxi - svx[q]; t.vy = vyi - svy[q]; t.vz = vzi - svz[q];
      t.mj = sm[q]; t.rej = sre[q]; t.fj = sf[q];
      t.drho = t.mj * (t.vx * t.gx + t.vy * t.gy + t.vz * t.gz);
      // Diffusion on fluid pairs only: psi_ij . grad W, psi = 2 (rho_ji - rho_ji^H) x_ji / (r^2 + eta^2).
      const double drho_dyn = (srho[q] - rhoi) - rhoH_coef * (up.x * t.dx + up.y * t.dy + up.z * t.dz);
      t.inv_e = 1.0 / (r2 + eta2);
      t.diffusion = -t.fj * drho_dyn * F * r2 * t.inv_e * svol_raw[q];  // svol_raw = m_j / rho_j
      const double vr = t.vx * t.dx + t.vy * t.dy + t.vz * t.dz;
      const double mu_av = h * vr / (r2 + av_eps);
      const double pi_any = (-av_a * mu_av + av_b * mu_av * mu_av) / (0.5 * (rhoi + t.rej));
      const double pi = vr < 0.0 ? pi_any : 0.0;  // approaching pairs only
      const double s = t.mj * (pr2i + spr2[q] + pi);
      t.ax = -s * t.gx; t.ay = -s * t.gy; t.az = -s * t.gz;
      return t;
    };
    double drho = 0, diffusion = 0, ax = 0, ay = 0, az = 0;
    double gxx = 0, gxy = 0, gxz = 0, gyx = 0, gyy = 0, gyz = 0, gzx = 0, gzy = 0, gzz = 0;
    // Two loops rather than one with a test: each has its own reductions (the gradient's nine are not free).
    if (viscous) {
      const double vol_i = ms[i] / re[i];
#pragma omp simd reduction(+ : drho, diffusion, ax, ay, az, gxx, gxy, gxz, gyx, gyy, gyz, gzx, gzy, gzz)
      for (std::uint32_t q = 0; q < n_row; ++q) {
        const PairTerms t = pair_terms(q);
        drho += t.drho; diffusion += t.diffusion; ax += t.ax; ay += t.ay; az += t.az;
        // Velocity gradient: a wall partner carries the no-slip velocity, the pair difference (1 + d_b/d_i) v_i.
        const double d_i = snx[q] * t.dx + sny[q] * t.dy + snz[q] * t.dz - sdepth[q];
        const double ratio = sdepth[q] / std::max(d_i, 1e-300);
        const double wall_scale = 1.0 + (d_i > sdepth[q] / beta_max ? ratio : beta_max);
        const double wx = wall_scale * vxi, wy = wall_scale * vyi, wz = wall_scale * vzi;
        const double ux = t.fj > 0 ? t.vx : wx, uy = t.fj > 0 ? t.vy : wy, uz = t.fj > 0 ? t.vz : wz;
        const double vol = t.mj / t.rej;
        pair_w[k0 + q] = morris_pair_weight(vol_i, vol, t.F, t.r2, t.inv_e, t.fj > 0, wall_scale);
        gxx -= vol * ux * t.gx; gxy -= vol * ux * t.gy; gxz -= vol * ux * t.gz;
        gyx -= vol * uy * t.gx; gyy -= vol * uy * t.gy; gyz -= vol * uy * t.gz;
        gzx -= vol * uz * t.gx; gzy -= vol * uz * t.gy; gzz -= vol * uz * t.gz;
      }
    } else {
#pragma omp simd reduction(+ : drho, diffusion, ax, ay, az)
      for (std::uint32_t q = 0; q < n_row; ++q) {
        const PairTerms t = pair_terms(q);
        drho += t.drho; diffusion += t.diffusion; ax += t.ax; ay += t.ay; az += t.az;
      }
    }
    drho_[i] = drho + dd_coef * diffusion;
    acc_[i] = Vec3{ax + g.x, ay + g.y, az + g.z};
    if (viscous) {
      const double G[3][3] = {{gxx, gxy, gxz}, {gyx, gyy, gyz}, {gzx, gzy, gzz}};
      const Sym3 eps = physics::deviatoric_strain_rate(G, dim);
      // Yield stress from this particle's pressure (eq 9), Papanastasiou viscosity (eq 10-11); no cap: the
      // implicit solve takes mu_eq as it is.
      const double mu_i = bingham ? bmc.viscosity(rheology::shear_rate(eps), p_[i]) : mu_newton;
      mu_max = std::max(mu_max, mu_i);
      mu_[i] = mu_i;
      tau_[i] = eps.scaled(mu_i);
    }
  }
  if (bingham && viscous) mu_evals_ += static_cast<std::int64_t>(n_fluid_);
  if (viscous) pair_w_build_ = list_builds_;
  mu_max_ = mu_max;
}

template void Simulation::evaluate_fused<true>(bool);
template void Simulation::evaluate_fused<false>(bool);

}  // namespace snowsph
