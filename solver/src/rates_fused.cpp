// The rates in one walk of the neighbour list, for every run whose momentum equation does not wait for the
// viscous stress: inviscid fluid, and the implicit treatment (its viscous term is solved after the step,
// implicit_viscosity.cpp). The two-pass evaluate() in rates.cpp remains for the explicit viscous forms,
// whose force needs every neighbour's stress first.
//
// Why a second version of the same sums: the pair loop is most of a step (docs/performance.md). One walk
// instead of two saves the second distance, kernel gradient and gather of each pair. A row is taken 16
// partners at a time: their records are copied into one block, field by field (partner_loads.hpp; gathering
// them field by field cost more than the arithmetic), and the pair terms of the 16 are computed as vectors
// of 16 lanes (lanes16.hpp), branch-free (selects, not ifs). Each sum stays a vector over the row and its
// lanes are added at the end, by halves, all sums at once. The sums are reordered by the lanes, so results
// differ from the two-pass loop at rounding level only; they still do not depend on the thread count (each
// particle's sum is one thread's, in list order within the lanes).
//
// Equations (Abdelrazek, Kimura & Shimizu 2014): continuity eq 24, momentum eq 25 with Monaghan's artificial
// viscosity eq 31-34, the velocity gradient eq 26-28 with Morris et al.'s (1997) no-slip wall velocity;
// density diffusion after Fourtakas et al. (2019) eq 9.
#include <algorithm>
#include <type_traits>

#include <omp.h>

#include "snowsph/lanes16.hpp"
#include "snowsph/implicit_viscosity.hpp"
#include "snowsph/physics.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

namespace {

using lanes::F16;

// The fields of a record (rates.cpp writes them): field c of a block's 16 partners at block + 16 c.
enum Field : std::size_t {
  kX = 0, kY, kZ, kVx, kVy, kVz, kMass, kFluid, kRhoEff, kRhoDev, kPRho2, kNx, kNy, kNz, kDepth, kVol
};
inline F16 field(const float* block, Field c) { return lanes::load(block + 16 * c); }

// x_i - x_j on one axis, with the minimum image on a periodic axis of length L (L = 0: not periodic).
template <bool Periodic>
inline F16 axis_delta(float a, F16 b, float L) {
  F16 d = a - b;
  if constexpr (Periodic) d -= L * lanes::nearbyint(d / (L > 0 ? L : 1.0f)) * static_cast<float>(L > 0);
  return d;
}

// The pass's constants (float, as the pair loops run).
struct PassConstants {
  float Lx, Ly, Lz;    // periods (0: not periodic)
  float h, inv_h;
  float a_in, a_out;   // kernel gradient: F = a_in (-2 + 1.5 R) for R < 1, -a_out (2 - R)^2 / (2 r) for 1 <= R < 2
  float eta2;          // 0.01 h^2
  float upx, upy, upz; // rho0 g / c0^2 times the up direction
  float av_a, av_b, av_eps;  // alpha c0, beta, epsilon h^2
  float ns_max;        // the largest d_b/d_i of the walls' no-slip factor (physics::no_slip_ratio)
  float stress_eps;    // Monaghan's (2000) artificial stress epsilon (physics::artificial_stress)
  float inv_w_dx;      // 1 / W(dx) with the kernel's alpha_d left out (as in kernel_shape())
};

// Particle i's own fields as its partners see them (its record), so that the two rows of a pair compute the
// same separation and the same pair weight to the last bit.
struct RowOwner {
  float x, y, z, vx, vy, vz, rho, drho, pr2;
  float lx, ly, lz;  // a fluid record's v - float(v) (rates.cpp)
  float vol;         // m_i / rho_eff_i
  explicit RowOwner(const float* r)
      : x(r[0]), y(r[1]), z(r[2]), vx(r[3]), vy(r[4]), vz(r[5]), rho(r[8]), drho(r[9]), pr2(r[10]), lx(r[11]),
        ly(r[12]), lz(r[13]), vol(r[15]) {}
};

// Branch-free kernel gradient F(r) = (dW/dr)/r (kernel.hpp): both pieces computed, one selected.
inline F16 kernel_F(const PassConstants& k, F16 R, F16 r) {
  const F16 q = lanes::max(2.0f - R, F16{});
  const F16 inner = k.a_in * (-2.0f + 1.5f * R);
  const F16 outer = -k.a_out * q * q / (2.0f * lanes::max(r, lanes::splat(k.h)));
  return R < 1.0f ? inner : outer;
}

// The cubic spline's shape W / alpha_d (kernel.hpp), branch-free: for the artificial stress's W(r)/W(dx).
inline F16 kernel_shape(F16 R) {
  const F16 q = lanes::max(2.0f - R, F16{});
  const F16 inner = 2.0f / 3.0f - R * R + 0.5f * R * R * R;
  return R < 1.0f ? inner : q * q * q * (1.0f / 6.0f);
}

// A boundary row's pair: continuity only (eq 24).
template <bool Periodic>
[[gnu::always_inline]] inline F16 wall_pair_drho(const PassConstants& k, const RowOwner& o, const float* B) {
  const F16 dx = axis_delta<Periodic>(o.x, field(B, kX), k.Lx), dy = axis_delta<Periodic>(o.y, field(B, kY), k.Ly),
            dz = axis_delta<Periodic>(o.z, field(B, kZ), k.Lz);
  const F16 r2 = dx * dx + dy * dy + dz * dz, r = lanes::sqrt(r2);
  const F16 F = kernel_F(k, r * k.inv_h, r);
  return field(B, kMass) * F *
         ((o.vx - field(B, kVx)) * dx + (o.vy - field(B, kVy)) * dy + (o.vz - field(B, kVz)) * dz);
}

// A fluid row's pair: its share of continuity, density diffusion and momentum (eq 24, 25, 31-34), and the
// pair data the velocity gradient reuses. Same: the artificial viscosity's epsilon h^2 equals the diffusion's
// eta^2 (0.01 h^2, the usual case), so the two share one division.
struct PairTerms {
  F16 dx, dy, dz, r2, inv_e, F, gx, gy, gz, vx, vy, vz, fj, drho, diffusion, ax, ay, az;
};
// Diffuse: density diffusion on (delta > 0); off, the term is neither computed nor summed (a scene pays only
// for what it uses: the dam breaks run without it). Stress: Monaghan's artificial stress on (epsilon > 0),
// likewise compiled out when off.
template <bool Periodic, bool Same, bool Diffuse, bool Stress>
[[gnu::always_inline]] inline PairTerms fluid_pair(const PassConstants& k, const RowOwner& o, const float* B) {
  PairTerms t;
  t.dx = axis_delta<Periodic>(o.x, field(B, kX), k.Lx);
  t.dy = axis_delta<Periodic>(o.y, field(B, kY), k.Ly);
  t.dz = axis_delta<Periodic>(o.z, field(B, kZ), k.Lz);
  const F16 r2 = t.dx * t.dx + t.dy * t.dy + t.dz * t.dz, r = lanes::sqrt(r2);
  const F16 R = r * k.inv_h;
  const F16 F = kernel_F(k, R, r);
  t.r2 = r2; t.F = F;
  t.gx = F * t.dx; t.gy = F * t.dy; t.gz = F * t.dz;
  t.vx = o.vx - field(B, kVx); t.vy = o.vy - field(B, kVy); t.vz = o.vz - field(B, kVz);
  const F16 mj = field(B, kMass);
  t.fj = field(B, kFluid);
  t.drho = mj * (t.vx * t.gx + t.vy * t.gy + t.vz * t.gz);
  // Diffusion on fluid pairs only: psi_ij . grad W, psi = 2 (rho_ji - rho_ji^H) x_ji / (r^2 + eta^2).
  t.inv_e = 1.0f / (r2 + k.eta2);
  if constexpr (Diffuse) {
    const F16 drho_dyn = (field(B, kRhoDev) - o.drho) - (k.upx * t.dx + k.upy * t.dy + k.upz * t.dz);
    t.diffusion = -t.fj * drho_dyn * F * r2 * t.inv_e * field(B, kVol);  // fluid pairs: V_j = m_j / rho_j
  } else {
    t.diffusion = F16{};
  }
  const F16 vr = t.vx * t.dx + t.vy * t.dy + t.vz * t.dz;
  F16 inv_av;
  if constexpr (Same) inv_av = t.inv_e;
  else inv_av = 1.0f / (r2 + k.av_eps);
  const F16 mu_av = k.h * vr * inv_av;
  const F16 pi_any = (-k.av_a * mu_av + k.av_b * mu_av * mu_av) / (0.5f * (o.rho + field(B, kRhoEff)));
  const F16 pi = vr < 0.0f ? pi_any : F16{};  // approaching pairs only
  F16 stress{};
  if constexpr (Stress) {  // physics::artificial_stress(), lane by lane
    const F16 f = kernel_shape(R) * k.inv_w_dx, f2 = f * f;
    stress = k.stress_eps * (std::max(-o.pr2, 0.0f) + lanes::max(-field(B, kPRho2), F16{})) * (f2 * f2);
  }
  const F16 s = mj * (o.pr2 + field(B, kPRho2) + pi + stress);
  t.ax = -s * t.gx; t.ay = -s * t.gy; t.az = -s * t.gz;
  return t;
}

// The sums of a fluid row: continuity, diffusion, the acceleration (3) and, viscous, the velocity gradient's
// nine, in that order.
enum Sum : std::size_t { kDrho = 0, kDiffusion, kAx, kAy, kAz, kGxx, kInviscidSums = kGxx, kViscousSums = kGxx + 9 };

// The viscous row's pair: fluid_pair()'s terms, the velocity gradient's (eq 26-28) and the pair weight of
// the implicit solve (implicit_viscosity.hpp), which this pass has every factor of at hand.
template <bool Periodic, bool Same, bool Diffuse, bool Stress>
[[gnu::always_inline]] inline F16 viscous_pair(const PassConstants& k, const RowOwner& o, const float* B,
                                                F16 (&acc)[kViscousSums]) {
  const PairTerms t = fluid_pair<Periodic, Same, Diffuse, Stress>(k, o, B);
  acc[kDrho] += t.drho; acc[kAx] += t.ax; acc[kAy] += t.ay; acc[kAz] += t.az;
  if constexpr (Diffuse) acc[kDiffusion] += t.diffusion;
  // Velocity gradient: a wall partner carries the no-slip velocity, the pair difference (1 + d_b/d_i) v_i.
  const F16 nx = field(B, kNx), ny = field(B, kNy), nz = field(B, kNz), depth = field(B, kDepth);
  const F16 d_i = nx * t.dx + ny * t.dy + nz * t.dz - depth;
  const F16 ratio = depth / lanes::max(d_i, lanes::splat(1e-30f));
  const F16 wall_scale = 1.0f + (d_i > depth / k.ns_max ? ratio : lanes::splat(k.ns_max));
  // A fluid partner's difference v_i - v_j to float precision of the difference itself, not of the
  // velocities: the float parts' difference (exact when the two are within a factor 2, by Sterbenz's
  // lemma; a sliding plug's are) plus the difference of the parts float dropped, which a fluid record
  // carries where a wall's carries its normal. From the float velocities alone each difference would
  // carry their rounding (4.8e-7 m/s at 4 m/s), a shear rate of about 1e-4 1/s inside a sliding plug,
  // where the Papanastasiou term's m gamma (m = 1000 s) must resolve 1e-3 1/s.
  const auto fluid = t.fj > 0.0f;
  const F16 ux = fluid ? t.vx + (o.lx - nx) : wall_scale * o.vx;
  const F16 uy = fluid ? t.vy + (o.ly - ny) : wall_scale * o.vy;
  const F16 uz = fluid ? t.vz + (o.lz - nz) : wall_scale * o.vz;
  const F16 vol = field(B, kVol);
  const F16 vux = vol * ux, vuy = vol * uy, vuz = vol * uz;
  acc[kGxx + 0] -= vux * t.gx; acc[kGxx + 1] -= vux * t.gy; acc[kGxx + 2] -= vux * t.gz;
  acc[kGxx + 3] -= vuy * t.gx; acc[kGxx + 4] -= vuy * t.gy; acc[kGxx + 5] -= vuy * t.gz;
  acc[kGxx + 6] -= vuz * t.gx; acc[kGxx + 7] -= vuz * t.gy; acc[kGxx + 8] -= vuz * t.gz;
  return morris_pair_weight(lanes::splat(o.vol), vol, t.F, t.r2, t.inv_e, fluid, wall_scale);
}

}  // namespace

template <bool Periodic>
void Simulation::evaluate_fused(bool viscous, RateMaxima* maxima, const std::function<void()>* before,
                                std::chrono::steady_clock::time_point* before_done) {
  const std::uint8_t* wall = passive_.data();  // 1 for boundary particles
  const detail::Record* rec = records_.data();  // evaluate() wrote them for this state
  const bool scan = cfg_.neighbors == NeighborStorage::CellScan;  // no list: each particle's partners found now
  const std::uint32_t* off = nl_.offset.data(); const std::uint32_t* list = nl_.index.data();
  const std::size_t list_end = nl_.index.size();
  const Vec3 Ld = search_.periods();

  // The pair loops run in float, 16 lanes wide, on the float records (partner_loads.hpp); each particle's
  // sums leave them as float and are finished in double. Positions are absolute in float, so a pair's
  // separation carries an error of about 1e-7 m on the 5-m flume (ulp at 4 m: 4.8e-7 m), against h = 0.013
  // m; velocities of 6e-8 relative. docs/performance-log.md, session 10, gives what it does to the validation.
  const double hd = kernel_.h();
  const double rho0 = cfg_.rho0;
  const double g_mag = cfg_.g_magnitude();
  const Vec3 up = g_mag > 0 ? cfg_.gravity * (-1.0 / g_mag) : Vec3{};
  const double rhoH_coef = rho0 * g_mag / (c0_ * c0_);
  const auto& av = cfg_.art_visc;
  const auto f = [](double v) { return static_cast<float>(v); };
  const PassConstants k{f(Ld.x), f(Ld.y), f(Ld.z), f(hd), f(1.0 / hd),
                        f(kernel_.alpha() / (hd * hd)), f(kernel_.alpha() / hd), f(0.01 * hd * hd),
                        f(rhoH_coef * up.x), f(rhoH_coef * up.y), f(rhoH_coef * up.z),
                        f(av.alpha * c0_), f(av.beta), f(av.epsilon * hd * hd), f(cfg_.material.no_slip_ratio_max()),
                        f(cfg_.artificial_stress), f(kernel_.alpha() / kernel_.W(cfg_.dx))};
  const bool stress_on = cfg_.artificial_stress > 0;
  const bool same_eps = k.av_eps == k.eta2;
  const double dd_coef = 2.0 * cfg_.density_diffusion.delta * hd * c0_;  // 2 delta h c0, Fourtakas et al. (2019) eq 9
  const bool diffusion_on = dd_coef != 0;
  const double mu_newton = cfg_.material.viscosity;
  const bool bingham = cfg_.material.model == MaterialModel::BinghamMohrCoulomb;
  const rheology::BinghamMohrCoulomb& bmc = cfg_.material.bingham;
  const int dim = cfg_.dim;
  double mu_max = viscous && !bingham ? mu_newton : 0.0;
  // The viscous (half-step) evaluation also leaves each fluid row's pair weights for the implicit solve
  // (implicit_viscosity.hpp): it has every factor of them at hand, and the solve's own assembly at x^{n+1}
  // cost as much as this whole pass (docs/performance.md). The list is the Verlet list here: cell_scan is
  // refused with viscosity.
  if (viscous) pair_w_.resize(nl_.index.size());
  float* pair_w = pair_w_.data();

  // Particle i's row; returns mu_i, 0 for a wall.
  const auto row = [&](std::size_t i) __attribute__((always_inline)) -> double {
    const RowOwner o(rec[i].v);
    // The partners: idx[k0 .. k1) of the list, or of this thread's buffer filled by the scan (walls: fluid only).
    const std::uint32_t* idx = list;
    std::uint32_t k0 = 0, k1 = 0;
    std::size_t idx_end = list_end;  // the entries readable at idx
    if (scan) {
      std::vector<std::uint32_t>& buf = scan_buf_[static_cast<std::size_t>(omp_get_thread_num())];
      k1 = static_cast<std::uint32_t>(scan_.neighbors(i, P_.x[i], wall[i] != 0, buf.data()));
      idx = buf.data();
      idx_end = buf.size();
    } else {
      k0 = off[i]; k1 = off[i + 1];
    }
    const std::uint32_t n_row = k1 - k0;
    // Partners q .. q + 15 into B. The pair loops run over whole blocks of 16 lanes: the last block's spare
    // lanes take the entries after the row, and a zero mass and volume there make every sum below take
    // exactly zero from them (each term carries m_j or V_j; the zeros are selected, not multiplied in, and the
    // other fields are finite). Those entries are the next rows' partners: particles taking part, whose
    // records this evaluation wrote (a scan buffer's leftovers are earlier rows' partners, records as finite).
    // Without this, each row's last n_row % 16 partners went through a scalar remainder loop at a sixteenth
    // of the speed: on the Kato flume about a tenth of a fluid row (66 entries) and all of a wall's (9);
    // docs/performance-log.md, sessions 14 and 17. Only a block that would read past the end of the list takes
    // a copy of its entries, padded with the row's last.
    alignas(64) float B[16 * detail::kRecord];
    const auto load_block = [&](std::uint32_t q) __attribute__((always_inline)) {
      const std::uint32_t n = std::min<std::uint32_t>(16, n_row - q);
      const std::uint32_t* ib = idx + k0 + q;
      alignas(64) std::uint32_t padded[16];
      if (k0 + q + 16 > idx_end) {
        for (std::uint32_t l = 0; l < 16; ++l) padded[l] = ib[std::min(l, n - 1)];
        ib = padded;
      }
      detail::gather_record_block(rec, ib, B);
      if (n < 16) {
        const auto live = lanes::first(n);
        lanes::store(B + 16 * kMass, live ? field(B, kMass) : F16{});
        lanes::store(B + 16 * kVol, live ? field(B, kVol) : F16{});
      }
      return n;
    };
    if (wall[i]) {
      // A boundary particle: continuity only (eq 24); its partners are all fluid.
      F16 drho{};
      for (std::uint32_t q = 0; q < n_row; q += 16) {
        load_block(q);
        drho += wall_pair_drho<Periodic>(k, o, B);
      }
      drho_[i] = lanes::lane_sum(drho);
      acc_pairs_[i] = {0.0f, 0.0f, 0.0f};
      return 0.0;
    }
    // The rest of the row, compiled eight times: with one division shared (same) and without, with density
    // diffusion and without, with the artificial stress and without. Inlined by force: when GCC left it a
    // function of its own, the pair loops ran 3.5 times slower (docs/performance-log.md, session 15).
    float sum[kViscousSums];
    const auto row_sums = [&](auto same, auto diffuse, auto stress) __attribute__((always_inline)) {
      constexpr bool Same = decltype(same)::value, Diffuse = decltype(diffuse)::value;
      constexpr bool Stress = decltype(stress)::value;
      if (viscous) {
        F16 acc[kViscousSums] = {};
        for (std::uint32_t q = 0; q < n_row; q += 16) {
          const std::uint32_t n = load_block(q);
          const F16 w = viscous_pair<Periodic, Same, Diffuse, Stress>(k, o, B, acc);
          lanes::store_first(pair_w + k0 + q, w, n);  // the weights for the solve (float there too)
        }
        lanes::lane_sums(acc, sum);
      } else {
        F16 acc[kInviscidSums] = {};
        for (std::uint32_t q = 0; q < n_row; q += 16) {
          load_block(q);
          const PairTerms t = fluid_pair<Periodic, Same, Diffuse, Stress>(k, o, B);
          acc[kDrho] += t.drho; acc[kAx] += t.ax; acc[kAy] += t.ay; acc[kAz] += t.az;
          if constexpr (Diffuse) acc[kDiffusion] += t.diffusion;
        }
        lanes::lane_sums(acc, sum);
      }
    };
    const auto with_eps = [&](auto diffuse, auto stress) __attribute__((always_inline)) {
      if (same_eps) row_sums(std::true_type{}, diffuse, stress);
      else row_sums(std::false_type{}, diffuse, stress);
    };
    const auto with_stress = [&](auto diffuse) __attribute__((always_inline)) {
      if (stress_on) with_eps(diffuse, std::true_type{});
      else with_eps(diffuse, std::false_type{});
    };
    if (diffusion_on) with_stress(std::true_type{});
    else with_stress(std::false_type{});
    drho_[i] = double{sum[kDrho]} + dd_coef * double{sum[kDiffusion]};
    acc_pairs_[i] = {sum[kAx], sum[kAy], sum[kAz]};  // gravity is added where it is read (accel())
    if (viscous) {
      const float* g = sum + kGxx;
      const double G[3][3] = {{g[0], g[1], g[2]}, {g[3], g[4], g[5]}, {g[6], g[7], g[8]}};
      const Sym3 eps = physics::deviatoric_strain_rate(G, dim);
      // Yield stress from this particle's pressure (eq 9), Papanastasiou viscosity (eq 10-11); no cap: the
      // implicit solve takes mu_eq as it is.
      const double mu_i = bingham ? bmc.viscosity(rheology::shear_rate(eps), p_[i]) : mu_newton;
      mu_[i] = mu_i;  // (no stress kept: the implicit solve takes mu_eq, and nothing reads tau here)
      return mu_i;
    }
    return 0.0;
  };
  // The fluid rows, then the walls', each split into one contiguous block per thread by for_each_active(),
  // so a thread takes the rows whose records it wrote in evaluate() and whose state it advances in step().
  // Most of a row's partners are its neighbours in the cell order, so they are that thread's too, and stay
  // in its core's caches. With the two vCPUs far apart (a cache line passed between them in 250 ns rather
  // than 55: the host does that for minutes at a time, docs/performance-log.md, session 18) the dynamic chunks
  // of 256 rows this replaced fetched their partners from the other core: in-process A/B on the Kato
  // flume, this pass 13-16 % faster there. (Both lambdas inlined by force: without it the pass ran 13 %
  // slower.) Each thread's time here moves the blocks' cuts (work_split.hpp): when the host runs one vCPU
  // slower, the faster thread takes more rows, in this loop and in every loop over for_each_active().
  // The time step's maxima over the fluid's rows just computed, by the thread that computed them: no barrier,
  // no region of its own (for_each_fluid_slot() gives each thread the same fluid as for_each_active()).
  const bool want_maxima = maxima && fluid_idx_.size() == n_fluid_;
  bool whole_team = true;
  double v_max = 0, a_max = 0;  // (squares until the end)
#pragma omp parallel num_threads(threads_) reduction(max : mu_max, v_max, a_max)
  {
    if (before) {  // (every row reads its partners' records: all written first)
      (*before)();
#pragma omp barrier
      if (omp_get_thread_num() == 0) *before_done = std::chrono::steady_clock::now();
    }
    const double t0 = omp_get_wtime();
    for_each_active([&](std::size_t i) __attribute__((always_inline)) { mu_max = std::max(mu_max, row(i)); });
    const int t = omp_get_thread_num();
    if (omp_get_num_threads() == threads_) busy_[static_cast<std::size_t>(t)] = omp_get_wtime() - t0;
    else if (t == 0) whole_team = false;  // (a smaller team: equal blocks, no timing)
    if (want_maxima) for_each_fluid_slot([&](std::size_t f) { add_rate_maxima(f, v_max, a_max); });
  }
  if (want_maxima) *maxima = RateMaxima{std::sqrt(v_max), std::sqrt(a_max), true};
  if (whole_team) split_.rebalance(busy_.data());
  if (bingham && viscous) mu_evals_ += static_cast<std::int64_t>(n_fluid_);
  if (viscous) pair_w_build_ = list_builds_;
  mu_max_ = mu_max;
}

template void Simulation::evaluate_fused<true>(bool, RateMaxima*, const std::function<void()>*,
                                              std::chrono::steady_clock::time_point*);
template void Simulation::evaluate_fused<false>(bool, RateMaxima*, const std::function<void()>*,
                                               std::chrono::steady_clock::time_point*);

}  // namespace snowsph
