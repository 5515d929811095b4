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
#include <type_traits>

#include <omp.h>

#include "snowsph/implicit_viscosity.hpp"
#include "snowsph/physics.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

namespace {

// x_i - x_j on one axis, with the minimum image on a periodic axis of length L (L = 0: not periodic).
template <bool Periodic>
inline float axis_delta(float a, float b, float L) {
  float d = a - b;
  if constexpr (Periodic) d -= L * std::nearbyint(d / (L > 0 ? L : 1.0f)) * (L > 0);
  return d;
}

}  // namespace

template <bool Periodic>
void Simulation::evaluate_fused(bool viscous) {
  const std::uint8_t* wall = passive_.data();  // 1 for boundary particles
  const detail::Record* rec = records_.data();  // evaluate() wrote them for this state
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
    // 16 fields of stride floats (stride Records), and the row's pair weights
    for (auto& buf : row_scratch_) buf.resize(scratch_stride_ + scratch_stride_ / detail::kRecord);
    scratch_build_ = list_builds_;
  }
  const std::size_t st = scratch_stride_;
  const Vec3 Ld = search_.periods();

  // The pair loops run in float, 16 lanes wide, on the float records (partner_loads.hpp); each particle's
  // sums leave them as float and are finished in double. Positions are absolute in float, so a pair's
  // separation carries an error of about 1e-7 m on the 5-m flume (ulp at 4 m: 4.8e-7 m), against h = 0.013
  // m; velocities of 6e-8 relative. docs/performance.md, session 10, gives what it does to the validation.
  const float Lx = static_cast<float>(Ld.x), Ly = static_cast<float>(Ld.y), Lz = static_cast<float>(Ld.z);
  const double hd = kernel_.h();
  const float h = static_cast<float>(hd), inv_h = static_cast<float>(1.0 / hd);
  const float a_in = static_cast<float>(kernel_.alpha() / (hd * hd));  // F = a_in (-2 + 1.5 R) for R < 1 (kernel.hpp)
  const float a_out = static_cast<float>(kernel_.alpha() / hd);      // F = -a_out (2 - R)^2 / (2 r) for 1 <= R < 2
  const double rho0 = cfg_.rho0;
  const double delta = cfg_.density_diffusion.delta;
  const double dd_coef = 2.0 * delta * hd * c0_;  // 2 delta h c0, Fourtakas et al. (2019) eq 9
  const float eta2 = static_cast<float>(0.01 * hd * hd);
  const double g_mag = cfg_.g_magnitude();
  const Vec3 up = g_mag > 0 ? cfg_.gravity * (-1.0 / g_mag) : Vec3{};
  const float rhoH_coef = static_cast<float>(rho0 * g_mag / (c0_ * c0_));
  const float upx = static_cast<float>(rhoH_coef * up.x), upy = static_cast<float>(rhoH_coef * up.y),
              upz = static_cast<float>(rhoH_coef * up.z);  // rho0 g / c0^2 times the up direction
  const auto& av = cfg_.art_visc;
  const float av_a = static_cast<float>(av.alpha * c0_), av_b = static_cast<float>(av.beta),
              av_eps = static_cast<float>(av.epsilon * hd * hd);
  const bool same_eps = av_eps == eta2;
  const double mu_newton = cfg_.material.viscosity;
  const bool bingham = cfg_.material.model == MaterialModel::BinghamMohrCoulomb;
  const rheology::BinghamMohrCoulomb& bmc = cfg_.material.bingham;
  const int dim = cfg_.dim;
  constexpr float beta_max = 1.5f;  // physics::no_slip_ratio
  double mu_max = viscous && !bingham ? mu_newton : 0.0;
  // The viscous (half-step) evaluation also leaves each fluid row's pair weights for the implicit solve
  // (implicit_viscosity.hpp): it has every factor of them at hand, and the solve's own assembly at x^{n+1}
  // cost as much as this whole pass (docs/performance.md). The list is the Verlet list here: cell_scan is
  // refused with viscosity.
  if (viscous) pair_w_.resize(nl_.index.size());
  float* pair_w = pair_w_.data();

  // Branch-free kernel gradient F(r) = (dW/dr)/r (kernel.hpp): both pieces computed, one selected. Under GCC's
  // default -ftrapping-math a division inside a conditional arm stops the loop from vectorising.
  const auto kernel_F = [=](float R, float r) {
    const float q = std::max(2.0f - R, 0.0f);
    const float inner = a_in * (-2.0f + 1.5f * R);
    const float outer = -a_out * q * q / (2.0f * std::max(r, h));
    return R < 1.0f ? inner : outer;
  };
  const std::size_t na = active_.size();
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 256) reduction(max : mu_max)
  for (std::size_t a = 0; a < na; ++a) {
    const std::size_t i = active_[a];
    // Particle i's own fields as its partners see them (its record), so that the two rows of a pair compute
    // the same separation and the same pair weight to the last bit.
    const float* ri = rec[i].v;
    const float xi = ri[0], yi = ri[1], zi = ri[2], vxi = ri[3], vyi = ri[4], vzi = ri[5];
    // The partners: idx[k0 .. k1) of the list, or of this thread's buffer filled by the scan (walls: fluid only).
    const std::uint32_t* idx = list;
    std::uint32_t k0 = 0, k1 = 0;
    if (scan) {
      std::uint32_t* buf = scan_buf_[static_cast<std::size_t>(omp_get_thread_num())].data();
      k1 = static_cast<std::uint32_t>(scan_.neighbors(i, P_.x[i], wall[i] != 0, buf));
      idx = buf;
    } else {
      k0 = off[i]; k1 = off[i + 1];
    }
    // The row's partners, field by field: S[c * st + q] for partner idx[k0 + q].
    const std::uint32_t n_row = k1 - k0;
    float* S = row_scratch_[static_cast<std::size_t>(omp_get_thread_num())].data()->v;
    detail::gather_records(rec, idx + k0, n_row, S, st);
    // The pair loops run over whole blocks of 16 lanes: gather_records() fills the last block's spare lanes
    // with the row's last partner, and a zero mass and volume there make every sum below take exactly zero
    // from them (each term carries m_j or V_j). Without this, each row's last n_row % 16 partners went
    // through the compiler's scalar remainder loop at a sixteenth of the speed: on the Kato flume about a
    // tenth of a fluid row (66 entries) and all of a wall's (9); docs/performance.md, session 14.
    const std::uint32_t n_pad = (n_row + 15u) & ~15u;
    for (std::uint32_t q = n_row; q < n_pad; ++q) { S[6 * st + q] = 0.0f; S[15 * st + q] = 0.0f; }
    const float* __restrict sx = S;
    const float* __restrict sy = S + st;
    const float* __restrict sz = S + 2 * st;
    const float* __restrict svx = S + 3 * st;
    const float* __restrict svy = S + 4 * st;
    const float* __restrict svz = S + 5 * st;
    const float* __restrict sm = S + 6 * st;
    if (wall[i]) {
      // A boundary particle: continuity only (eq 24); its partners are all fluid.
      float drho = 0;
#pragma omp simd reduction(+ : drho)
      for (std::uint32_t q = 0; q < n_pad; ++q) {
        const float dx = axis_delta<Periodic>(xi, sx[q], Lx), dy = axis_delta<Periodic>(yi, sy[q], Ly),
                    dz = axis_delta<Periodic>(zi, sz[q], Lz);
        const float r2 = dx * dx + dy * dy + dz * dz, r = std::sqrt(r2), R = r * inv_h;
        const float F = kernel_F(R, r);
        drho += sm[q] * F * ((vxi - svx[q]) * dx + (vyi - svy[q]) * dy + (vzi - svz[q]) * dz);
      }
      drho_[i] = drho;
      acc_pairs_[i] = {0.0f, 0.0f, 0.0f};
      continue;
    }
    const float* __restrict sf = S + 7 * st;
    const float* __restrict sre = S + 8 * st;
    const float* __restrict srho = S + 9 * st;  // rho - rho0
    const float* __restrict spr2 = S + 10 * st;
    const float* __restrict snx = S + 11 * st;
    const float* __restrict sny = S + 12 * st;
    const float* __restrict snz = S + 13 * st;
    const float* __restrict sdepth = S + 14 * st;
    const float* __restrict svol = S + 15 * st;  // m_j / rho_eff_j (rates.cpp)
    float* __restrict sw = S + 16 * st;
    const float rhoi = ri[8], drhoi = ri[9], pr2i = ri[10];
    const float lxi = ri[11], lyi = ri[12], lzi = ri[13];  // a fluid record's v - float(v) (rates.cpp)
    // Pair q's share of continuity, density diffusion and momentum (eq 24, 25, 31-34), and the pair data the
    // velocity gradient reuses. Inlined into the vector loops below.
    struct PairTerms {
      float dx, dy, dz, r2, inv_e, F, gx, gy, gz, vx, vy, vz, mj, rej, fj, drho, diffusion, ax, ay, az;
    };
    // same: the artificial viscosity's epsilon h^2 equals the diffusion's eta^2 (0.01 h^2, the usual case), so
    // the two share one division.
    const auto pair_terms = [&](std::uint32_t q, auto same) {
      PairTerms t;
      t.dx = axis_delta<Periodic>(xi, sx[q], Lx);
      t.dy = axis_delta<Periodic>(yi, sy[q], Ly);
      t.dz = axis_delta<Periodic>(zi, sz[q], Lz);
      const float r2 = t.dx * t.dx + t.dy * t.dy + t.dz * t.dz, r = std::sqrt(r2), R = r * inv_h;
      const float F = kernel_F(R, r);
      t.r2 = r2; t.F = F;
      t.gx = F * t.dx; t.gy = F * t.dy; t.gz = F * t.dz;
      t.vx = vxi - svx[q]; t.vy = vyi - svy[q]; t.vz = vzi - svz[q];
      t.mj = sm[q]; t.rej = sre[q]; t.fj = sf[q];
      t.drho = t.mj * (t.vx * t.gx + t.vy * t.gy + t.vz * t.gz);
      // Diffusion on fluid pairs only: psi_ij . grad W, psi = 2 (rho_ji - rho_ji^H) x_ji / (r^2 + eta^2).
      const float drho_dyn = (srho[q] - drhoi) - (upx * t.dx + upy * t.dy + upz * t.dz);
      t.inv_e = 1.0f / (r2 + eta2);
      t.diffusion = -t.fj * drho_dyn * F * r2 * t.inv_e * svol[q];  // fluid pairs: svol = m_j / rho_j
      const float vr = t.vx * t.dx + t.vy * t.dy + t.vz * t.dz;
      float inv_av;
      if constexpr (decltype(same)::value) inv_av = t.inv_e;
      else inv_av = 1.0f / (r2 + av_eps);
      const float mu_av = h * vr * inv_av;
      const float pi_any = (-av_a * mu_av + av_b * mu_av * mu_av) / (0.5f * (rhoi + t.rej));
      const float pi = vr < 0.0f ? pi_any : 0.0f;  // approaching pairs only
      const float s = t.mj * (pr2i + spr2[q] + pi);
      t.ax = -s * t.gx; t.ay = -s * t.gy; t.az = -s * t.gz;
      return t;
    };
    // The rest of the row, compiled twice: with one division shared (same) and without. Inlined by force: when
    // GCC left it a function of its own, the pair loops ran 3.5 times slower (docs/performance.md, session 15).
    const auto finish_row = [&](auto same) __attribute__((always_inline)) {
      float drho = 0, diffusion = 0, ax = 0, ay = 0, az = 0;
      float gxx = 0, gxy = 0, gxz = 0, gyx = 0, gyy = 0, gyz = 0, gzx = 0, gzy = 0, gzz = 0;
      // Two loops rather than one with a test: each has its own reductions (the gradient's nine are not free).
      if (viscous) {
        const float vol_i = ri[15];  // m_i / rho_eff_i as the partners' rows see it
#pragma omp simd reduction(+ : drho, diffusion, ax, ay, az, gxx, gxy, gxz, gyx, gyy, gyz, gzx, gzy, gzz)
        for (std::uint32_t q = 0; q < n_pad; ++q) {
          const PairTerms t = pair_terms(q, same);
          drho += t.drho; diffusion += t.diffusion; ax += t.ax; ay += t.ay; az += t.az;
          // Velocity gradient: a wall partner carries the no-slip velocity, the pair difference (1 + d_b/d_i) v_i.
          const float d_i = snx[q] * t.dx + sny[q] * t.dy + snz[q] * t.dz - sdepth[q];
          const float ratio = sdepth[q] / std::max(d_i, 1e-30f);
          const float wall_scale = 1.0f + (d_i > sdepth[q] / beta_max ? ratio : beta_max);
          const float wx = wall_scale * vxi, wy = wall_scale * vyi, wz = wall_scale * vzi;
          // A fluid partner's difference v_i - v_j to float precision of the difference itself, not of the
          // velocities: the float parts' difference (exact when the two are within a factor 2, by Sterbenz's
          // lemma; a sliding plug's are) plus the difference of the parts float dropped, which a fluid record
          // carries where a wall's carries its normal. From the float velocities alone each difference would
          // carry their rounding (4.8e-7 m/s at 4 m/s), a shear rate of about 1e-4 1/s inside a sliding plug,
          // where the Papanastasiou term's m gamma (m = 1000 s) must resolve 1e-3 1/s.
          const float fx = t.vx + (lxi - snx[q]), fy = t.vy + (lyi - sny[q]), fz = t.vz + (lzi - snz[q]);
          const float ux = t.fj > 0 ? fx : wx, uy = t.fj > 0 ? fy : wy, uz = t.fj > 0 ? fz : wz;
          const float vol = svol[q];
          sw[q] = morris_pair_weight(vol_i, vol, t.F, t.r2, t.inv_e, t.fj > 0, wall_scale);
          gxx -= vol * ux * t.gx; gxy -= vol * ux * t.gy; gxz -= vol * ux * t.gz;
          gyx -= vol * uy * t.gx; gyy -= vol * uy * t.gy; gyz -= vol * uy * t.gz;
          gzx -= vol * uz * t.gx; gzy -= vol * uz * t.gy; gzz -= vol * uz * t.gz;
        }
        // The weights for the solve (float there too); a plain copy after the loop keeps the loop's stores in
        // the scratch line it already holds.
        std::copy(sw, sw + n_row, pair_w + k0);
      } else {
#pragma omp simd reduction(+ : drho, diffusion, ax, ay, az)
        for (std::uint32_t q = 0; q < n_pad; ++q) {
          const PairTerms t = pair_terms(q, same);
          drho += t.drho; diffusion += t.diffusion; ax += t.ax; ay += t.ay; az += t.az;
        }
      }
      drho_[i] = double{drho} + dd_coef * double{diffusion};
      acc_pairs_[i] = {ax, ay, az};  // gravity is added where it is read (accel())
      if (viscous) {
        const double G[3][3] = {{gxx, gxy, gxz}, {gyx, gyy, gyz}, {gzx, gzy, gzz}};
        const Sym3 eps = physics::deviatoric_strain_rate(G, dim);
        // Yield stress from this particle's pressure (eq 9), Papanastasiou viscosity (eq 10-11); no cap: the
        // implicit solve takes mu_eq as it is.
        const double mu_i = bingham ? bmc.viscosity(rheology::shear_rate(eps), p_[i]) : mu_newton;
        mu_max = std::max(mu_max, mu_i);
        mu_[i] = mu_i;  // (no stress kept: the implicit solve takes mu_eq, and nothing reads tau here)
      }
    };
    if (same_eps) finish_row(std::true_type{});
    else finish_row(std::false_type{});
  }
  if (bingham && viscous) mu_evals_ += static_cast<std::int64_t>(n_fluid_);
  if (viscous) pair_w_build_ = list_builds_;
  mu_max_ = mu_max;
}

template void Simulation::evaluate_fused<true>(bool);
template void Simulation::evaluate_fused<false>(bool);

}  // namespace snowsph
