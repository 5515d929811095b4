// The rates of change at the current state, in two passes over the neighbour list: continuity and the
// velocity gradient, then momentum. Used when the force needs every neighbour's viscous stress first (the
// explicit viscous forms); every other run takes the one-pass loop of rates_fused.cpp, dispatched from here.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

#include "snowsph/physics.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

namespace {
using Clock = std::chrono::steady_clock;
// Seconds since t, and t reset to now (the phase timer).
double lap(Clock::time_point& t) {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}
}  // namespace
// Deviatoric strain rate at particle i from the SPH velocity gradient (eq 26-28) of the field vel:
// G_ab = -sum_j V_j (v_i - v_j)_a (grad_i W_ij)_b. Wall partners carry Morris' no-slip velocity
// (physics::no_slip_ratio); walls themselves are fixed.
Sym3 Simulation::strain_rate(std::size_t i, const std::vector<Vec3>& vel) const {
  double G[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  const bool periodic = search_.any_periodic();
  const double ns_max = cfg_.material.no_slip_ratio_max();
  const bool fluid_i = P_.is_fluid(i);
  const Vec3 xi = P_.x[i], vi = vel[i];
  for (std::uint32_t k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
    const std::uint32_t j = nl_.index[k];
    const Vec3 d = periodic ? search_.displacement(xi, P_.x[j]) : xi - P_.x[j];
    const Vec3 gw = kernel_.F(std::sqrt(dot(d, d))) * d;
    const double vol = P_.mass[j] / rho_eff_[j];
    const Vec3 vij = P_.is_fluid(j) ? vi - vel[j]
                     : fluid_i ? (1.0 + physics::no_slip_ratio(P_.wall_normal[j], P_.wall_depth[j], d, ns_max)) * vi
                               : (-1.0 - physics::no_slip_ratio(P_.wall_normal[i], P_.wall_depth[i], -1.0 * d, ns_max)) * vel[j];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) G[a][b] -= vol * vij[a] * gw[b];
  }
  return physics::deviatoric_strain_rate(G, cfg_.dim);
}

// Rates of change at the current state: continuity (eq 24) into drho_, momentum (eq 25, 35) into acc_ (or
// acc_pairs_, the one-pass loop's).
void Simulation::evaluate(bool viscosity_needed, RateMaxima* maxima) {
  const double ns_max = cfg_.material.no_slip_ratio_max();  // the walls' no-slip cap (physics::no_slip_ratio)
  auto t_phase = Clock::now();
  const std::size_t n = P_.size();
  drho_.resize(n);
  const double rho0 = cfg_.rho0, gamma = cfg_.gamma, h = kernel_.h();
  const double mu = cfg_.material.viscosity;
  // The implicit treatment takes mu_eq from the half-step evaluation only, so the first one skips it.
  const bool viscous = cfg_.material.viscous() && viscosity_needed;
  const bool bingham = cfg_.material.model == MaterialModel::BinghamMohrCoulomb;
  const rheology::BinghamMohrCoulomb& bmc = cfg_.material.bingham;
  const bool implicit = cfg_.material.treatment == ViscosityTreatment::Implicit;
  // The cap belongs to the explicit treatment; the implicit solve takes mu_eq as it is.
  const double mu_cap = implicit ? std::numeric_limits<double>::infinity() : cfg_.viscosity_cap();
  if (viscous) mu_.resize(n);
  std::int64_t capped = 0;
  double mu_max = viscous && !bingham ? mu : 0.0;
  const auto& x = P_.x; const auto& v = P_.v; const auto& rho = P_.rho; const auto& m = P_.mass;
  const bool periodic = search_.any_periodic();
  const double delta = cfg_.density_diffusion.delta;
  const double dd_coef = 2.0 * delta * h * c0_;  // 2 delta h c0, Fourtakas et al. (2019) eq 9
  const double eta2 = 0.01 * h * h;
  const double g_mag = cfg_.g_magnitude();
  const Vec3 up = g_mag > 0 ? cfg_.gravity * (-1.0 / g_mag) : Vec3{};
  const double rhoH_coef = rho0 * g_mag / (c0_ * c0_);  // linearised hydrostatic density difference per m
  // (eta2 = 0.01 h^2 also guards the Morris viscous term below.)

  const bool fused = !viscous || implicit;
  acc_in_pairs_ = fused;
  if (fused) acc_pairs_.resize(n);
  else acc_.resize(n);
  // Per-particle pressure and density as the EOS saw them are kept only where something reads them later: the
  // two-pass loops below (all three), mu_eq (p) and the implicit solve and its Picard passes (p, rho_eff). An
  // inviscid run takes them from the records and stores none (24 B per particle at 10^6).
  const bool keep_p = cfg_.material.viscous();
  const bool keep_p_rho2 = !fused;
  if (keep_p) { p_.resize(n); rho_eff_.resize(n); }
  if (keep_p_rho2) p_rho2_.resize(n);
  // The stress itself only for the explicit tensor form, whose force takes each partner's.
  if (viscous && !implicit && cfg_.material.viscous_operator == ViscousOperator::StressTensor) tau_.resize(n);
  // Walls never move, so their position, velocity, mass and flag, and everyone's constants (wall normal and
  // depth), are written only when the numbering or the set of particles taking part may have changed (a
  // list build). The records are float (partner_loads.hpp); the density as its departure from rho0, whose
  // differences the diffusion takes (float keeps 7 digits of the departure, not of rho); the volume as
  // m / rho_eff, which is m / rho for fluid (the diffusion's, on fluid pairs only) and the velocity
  // gradient's and the pair weight's for everyone. A fluid particle has no wall normal and depth: with
  // viscosity its record carries there the part of its velocity that float dropped, v - float(v), so that
  // the velocity gradient takes differences as exact as from the double velocities (rates_fused.cpp),
  // without three gathers of them per entry.
  const bool all_records = records_.size() != n || records_build_ != list_builds_;
  if (fused) { records_.resize(n); records_build_ = list_builds_; }
  const bool velocity_low_parts = fused && cfg_.material.viscous();
  // Each thread takes the fluid (and walls) whose state it advanced in the predictor or corrector.
  const auto eos_row = [&](std::size_t i) {
    // Dynamic boundaries take pressure from their own density, floored at rho0 so that a wall only pushes.
    const double r = P_.is_fluid(i) ? rho[i] : std::max(rho[i], rho0);
    const double p = physics::tait_pressure(r, rho0, B_, gamma), p_rho2 = p / (r * r);
    if (keep_p) { p_[i] = p; rho_eff_[i] = r; }
    if (keep_p_rho2) p_rho2_[i] = p_rho2;
    if (fused) {
      float* f = records_[i].v;
      if (all_records || P_.is_fluid(i)) {
        f[0] = static_cast<float>(x[i].x); f[1] = static_cast<float>(x[i].y); f[2] = static_cast<float>(x[i].z);
        f[3] = static_cast<float>(v[i].x); f[4] = static_cast<float>(v[i].y); f[5] = static_cast<float>(v[i].z);
        f[6] = static_cast<float>(m[i]); f[7] = passive_[i] ? 0.0f : 1.0f;
      }
      f[8] = static_cast<float>(r); f[9] = static_cast<float>(rho[i] - rho0);
      f[10] = static_cast<float>(p_rho2); f[15] = static_cast<float>(m[i] / r);
      if (all_records) {
        const bool wall_data = !P_.wall_normal.empty();  // (dropped when inviscid: no term reads them)
        const Vec3 n_w = wall_data ? P_.wall_normal[i] : Vec3{};
        f[11] = static_cast<float>(n_w.x); f[12] = static_cast<float>(n_w.y); f[13] = static_cast<float>(n_w.z);
        f[14] = wall_data ? static_cast<float>(P_.wall_depth[i]) : 0.0f;
      }
      if (velocity_low_parts && P_.is_fluid(i)) {
        // From the velocity rounded afresh, not read back from f[3..5]: that load, across the stores just made,
        // missed the store forwarding and cost more than the rest of the loop. The empty asm makes the rounded
        // values opaque to the optimiser: without it GCC 12's vectoriser turned double(float(v)) back into v
        // for x and y here, and the low parts came out zero (test Viscous.BinghamViscosityIgnoresAUniformVelocity).
        float hx = static_cast<float>(v[i].x), hy = static_cast<float>(v[i].y), hz = static_cast<float>(v[i].z);
        asm("" : "+v"(hx), "+v"(hy), "+v"(hz));
        f[11] = static_cast<float>(v[i].x - double{hx}); f[12] = static_cast<float>(v[i].y - double{hy});
        f[13] = static_cast<float>(v[i].z - double{hz});
      }
    }
  };
  // The one-pass loop over a stored list runs the equation of state in its own parallel region, before a
  // barrier: one fork and join less per evaluation (about 3 us each on the Kato preview's 1.2-ms step on two
  // vCPUs, docs/performance-log.md, session 24). The cell scan refreshes its copy of the positions between
  // the two, in a region of its own.
  const bool eos_in_pass = fused && cfg_.neighbors != NeighborStorage::CellScan;
  if (!eos_in_pass) {
#pragma omp parallel num_threads(threads_)
    for_each_active(eos_row);
  }
  if (fused) {
    // The force does not wait for the stress: one vectorised walk of the list (rates_fused.cpp).
    if (!eos_in_pass) {
      phase_.density += lap(t_phase);
      scan_.refresh(x, threads_);
    }
    const std::function<void()> eos = [&] { for_each_active(eos_row); };  // (one call per thread)
    Clock::time_point eos_done = t_phase;
    if (periodic) evaluate_fused<true>(viscous, maxima, eos_in_pass ? &eos : nullptr, &eos_done);
    else evaluate_fused<false>(viscous, maxima, eos_in_pass ? &eos : nullptr, &eos_done);
    phase_.density += std::chrono::duration<double>(eos_done - t_phase).count();
    t_phase = eos_done;
    phase_.forces += lap(t_phase);
    return;
  }

  // Pass 1: continuity, and (with viscosity) the velocity gradient -> deviatoric stress (eq 26-28).
#pragma omp parallel num_threads(threads_) reduction(+ : capped) reduction(max : mu_max)
  {
  const auto row = [&](std::size_t i) {
    double drho = 0, diffusion = 0;
    const Vec3 xi = x[i], vi = v[i];
    const bool fluid_i = P_.is_fluid(i);
    // Velocity gradient G_ab = -sum_j V_j (v_i - v_j)_a (grad_i W_ij)_b in the same pass (as strain_rate()).
    double G[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    for (std::uint32_t k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
      const std::uint32_t j = nl_.index[k];
      const Vec3 d = periodic ? search_.displacement(xi, x[j]) : xi - x[j];
      const double r2 = dot(d, d);
      const double Fij = kernel_.F(std::sqrt(r2));
      const Vec3 gw = Fij * d;  // grad_i W_ij
      const Vec3 vij = vi - v[j];
      drho += m[j] * dot(vij, gw);
      if (viscous) {
        const double vol = m[j] / rho_eff_[j];
        const Vec3 vg = P_.is_fluid(j) ? vij
                        : fluid_i ? (1.0 + physics::no_slip_ratio(P_.wall_normal[j], P_.wall_depth[j], d, ns_max)) * vi
                                  : (-1.0 - physics::no_slip_ratio(P_.wall_normal[i], P_.wall_depth[i], -1.0 * d, ns_max)) * v[j];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) G[a][b] -= vol * vg[a] * gw[b];
      }
      if (delta > 0 && fluid_i && P_.is_fluid(j)) {
        // psi_ij . grad_i W_ij with psi_ij = 2 (rho_ji - rho_ji^H) x_ji / (r^2 + eta^2): fluid pairs only.
        const double drho_dyn = (rho[j] - rho[i]) - rhoH_coef * dot(up, d);
        diffusion -= drho_dyn * Fij * r2 / (r2 + eta2) * (m[j] / rho[j]);
      }
    }
    drho_[i] = drho + dd_coef * diffusion;
    if (viscous) {
      const Sym3 eps = physics::deviatoric_strain_rate(G, cfg_.dim);
      double mu_i = mu;
      if (bingham) {
        // Yield stress from this particle's pressure (eq 9), Papanastasiou viscosity (eq 10-11), then the cap.
        mu_i = bmc.viscosity(rheology::shear_rate(eps), p_[i]);
        if (mu_i > mu_cap) { mu_i = mu_cap; capped += fluid_i; }
        if (fluid_i) mu_max = std::max(mu_max, mu_i);  // (the viscous time step: a wall's mu_eq is never used)
      }
      mu_[i] = mu_i;
      if (!tau_.empty()) tau_[i] = eps.scaled(mu_i);
    }
  };
  for_each_active(row);
  }

  // Cap statistics count fluid particles only (a wall's mu_eq is never used: see the Morris term below).
  if (bingham && viscous) { cap_hits_ += capped; mu_evals_ += static_cast<std::int64_t>(n_fluid_); }
  mu_max_ = mu_max;
  phase_.density += lap(t_phase);

  // Pass 2: momentum for fluid particles; boundary particles stay fixed.
  const auto& av = cfg_.art_visc;
  const Vec3 g = cfg_.gravity;
  // Explicit viscous force, in one of two forms (the implicit solve applies the Morris form after the step).
  const bool viscous_force = viscous && !implicit;
  const bool tensor_form = viscous_force && cfg_.material.viscous_operator == ViscousOperator::StressTensor;
  const bool morris_form = viscous_force && !tensor_form;
  const double eps_stress = cfg_.artificial_stress, inv_w_dx = eps_stress > 0 ? 1.0 / kernel_.W(cfg_.dx) : 0.0;
#pragma omp parallel num_threads(threads_)
  {
  for_each_active([&](std::size_t i) {
    if (!P_.is_fluid(i)) { acc_[i] = Vec3{}; return; }
    const Vec3 xi = x[i], vi = v[i];
    const double pi_r2 = p_rho2_[i];
    Vec3 a{};
    Sym3 ti;
    if (tensor_form) ti = tau_[i].scaled(1.0 / (rho[i] * rho[i]));
    for (std::uint32_t k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
      const std::uint32_t j = nl_.index[k];
      const Vec3 d = periodic ? search_.displacement(xi, x[j]) : xi - x[j];
      const double r2 = dot(d, d), r = std::sqrt(r2), Fij = kernel_.F(r);
      const Vec3 gw = Fij * d;
      const double rhoj = rho_eff_[j];
      const double pi_ij = physics::artificial_viscosity(vi - v[j], d, r2, h, c0_, 0.5 * (rho[i] + rhoj),
                                                          av.alpha, av.beta, av.epsilon);
      const double stress =
          eps_stress > 0 ? physics::artificial_stress(eps_stress, pi_r2, p_rho2_[j], kernel_.W(r) * inv_w_dx) : 0.0;
      a -= (m[j] * (pi_r2 + p_rho2_[j] + pi_ij + stress)) * gw;
      if (morris_form) {
        // Morris et al. (1997) eq 30; a wall partner carries the no-slip velocity -(d_b/d_i) v_i.
        const bool wall = !P_.is_fluid(j);
        const double mu_sum = mu_[i] + (wall ? mu_[i] : mu_[j]);
        const double k = m[j] * mu_sum / (rho[i] * rhoj) * Fij * r2 / (r2 + eta2);
        a += k * (wall ? (1.0 + physics::no_slip_ratio(P_.wall_normal[j], P_.wall_depth[j], d, ns_max)) * vi : vi - v[j]);
      }
      if (tensor_form) {
        const Sym3& tj = tau_[j];
        const double s = 1.0 / (rhoj * rhoj);
        const Sym3 sum{ti.xx + tj.xx * s, ti.yy + tj.yy * s, ti.zz + tj.zz * s,
                       ti.xy + tj.xy * s, ti.xz + tj.xz * s, ti.yz + tj.yz * s};
        a += m[j] * sum.apply(gw);
      }
    }
    acc_[i] = a + g;
  });
  }
  phase_.forces += lap(t_phase);
}


}  // namespace snowsph
