// The implicit viscous step of Simulation::step() (after the explicit predictor-corrector): its inputs, made
// in the corrector's loop, and the backward-Euler solve with its Picard passes (implicit_viscosity.hpp).
#include <algorithm>
#include <chrono>
#include <string>

#include "phase_clock.hpp"
#include "snowsph/rheology.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

using detail::PhaseClock;

Simulation::SolveInputs Simulation::solve_inputs() {
  const int outer = picard_passes();
  const std::size_t nf = fluid_idx_.size();
  SolveInputs in;
  // With the extrapolated guess, dv_last_ (the last step's change, if valid) becomes dv_prev_ at the end.
  const InitialGuess guess = cfg_.material.solver_initial_guess;
  in.keep_prev = guess == InitialGuess::Extrapolated && outer == 1 && dv_last_.size() == nf && dv_numbering_ == numbering_;
  // With one pass per step and the two last steps' changes at hand, the guess is their linear
  // extrapolation 2 dv^n - dv^(n-1): the impulse changes smoothly from step to step, so the guess's error
  // is second order in dt rather than first.
  in.extrapolate = in.keep_prev && dv_prev_ok_ && dv_prev_.size() == nf;
  v_explicit_.resize(nf);  // per fluid slot
  if (in.extrapolate) dv_guess_.resize(nf);
  return in;
}

// Backward-Euler viscosity after the explicit step, with mu_eq from the step's second (half-step)
// evaluation. The position takes half the velocity change, as for a constant deceleration over the step, so a
// body held at rest by its yield stress does not drift by g dt^2 / 2 each step.
bool Simulation::viscous_step(double dt, const SolveInputs& in, std::size_t& bad) {
  const auto t0 = std::chrono::steady_clock::now();
  const int outer = picard_passes();
  // The operator's geometry comes from the half-step evaluation (x^{n+1/2}, rho^{n+1/2}, as mu_eq does: within
  // O(dt) of x^{n+1}, and backward Euler is first order in dt anyway), so the solve needs no list valid at
  // x^{n+1}; the next step's start checks it. Picard passes evaluate the strain rate at x^{n+1} and do need
  // one; after a rebuild the solver computes the weights there itself.
  const auto fresh = [&] { return pair_w_build_ == list_builds_ && pair_w_.size() == nl_.index.size(); };
  if (outer > 1 || !fresh()) update_neighbors(false);
  PhaseClock timer{phase_.viscous};
  const std::vector<float>* weights = fresh() ? &pair_w_ : nullptr;
  // The fluid's velocities only (walls do not move; on the flume most particles are walls): v_explicit_,
  // and the guess, came from the corrector (solve_inputs()).
  const std::size_t nf = fluid_idx_.size();
  if (outer > 1) v_picard_.resize(nf);
  // The density at x^{n+1} is read only where the weights are computed here (after a rebuild) and by the
  // Picard passes' strain rate; otherwise rho_eff_ keeps the half-step evaluation's, which nothing reads
  // before the next evaluation rewrites it. (After a rebuild active_ may have grown: taken as it is now.)
  if (outer > 1 || !weights) {
#pragma omp parallel num_threads(threads_)
    for_each_active([&](std::size_t i) { rho_eff_[i] = P_.is_fluid(i) ? P_.rho[i] : std::max(P_.rho[i], cfg_.rho0); });
  }
  const InitialGuess guess = cfg_.material.solver_initial_guess;
  const bool keep_prev = in.keep_prev, extrapolate = in.extrapolate;
  ViscousSolveStats st;
  auto& s = solve_stats_;
  const double picard_tol = cfg_.material.solver_picard_tolerance;
  int passes = 0;
  for (int pass = 0; pass < outer; ++pass) {
    if (pass > 0) {
      // Picard: mu_eq from the shear rate of the velocities just solved for, then solve again from the
      // explicit velocities. Without it mu_eq lags by half a step and yield depends on dt.
#pragma omp parallel for num_threads(threads_) schedule(static)
      for (std::size_t f = 0; f < fluid_idx_.size(); ++f) {
        const std::size_t i = fluid_idx_[f];
        mu_[i] = cfg_.material.bingham.viscosity(rheology::shear_rate(strain_rate(i, P_.v)), p_[i]);
      }
#pragma omp parallel for num_threads(threads_) schedule(static)
      for (std::size_t f = 0; f < nf; ++f) {
        const std::size_t i = fluid_idx_[f];
        v_picard_[f] = P_.v[i];
        P_.v[i] = v_explicit_[f];
      }
    }
    // Initial guess: the change the last solve made (this step's previous Picard pass, or the last step's),
    // while the numbering it is stored in is still the particles'.
    const bool have_guess = guess != InitialGuess::Explicit && dv_last_.size() == nf && dv_numbering_ == numbering_;
    st = viscous_solver_.solve(P_, nl_, search_, kernel_, mu_, rho_eff_, dt, cfg_.material.solver_tolerance,
                               cfg_.material.solver_max_iterations, threads_, fluid_idx_, P_.v, numbering_,
                               extrapolate ? &dv_guess_ : have_guess ? &dv_last_ : nullptr, weights);
    if (st.converged && guess != InitialGuess::Explicit) {
      if (dv_last_.size() != nf || dv_numbering_ != numbering_) dv_last_.assign(nf, Vec3{});
      dv_numbering_ = numbering_;
      // (The last pass's change is stored with the position update below, in one loop.)
      if (pass + 1 < outer) {
#pragma omp parallel for num_threads(threads_) schedule(static)
        for (std::size_t f = 0; f < fluid_idx_.size(); ++f) {
          const std::size_t i = fluid_idx_[f];
          dv_last_[f] = P_.v[i] - v_explicit_[f];
        }
      }
    }
    ++passes;
    ++s.solves;
    s.iterations += st.iterations;
    s.max_iterations = std::max(s.max_iterations, st.iterations);
    s.last_residual = st.residual;
    s.max_residual = std::max(s.max_residual, st.residual);
    s.factorizations += st.factorized;
    s.factor_seconds += st.factor_seconds;
    s.guessed += st.guessed;
    if (!st.converged) break;
    if (pass > 0 && picard_tol > 0) {
      // Converged when the velocities moved less than picard_tol of their own size since the last pass.
      double dv2 = 0, v2 = 0;
#pragma omp parallel for num_threads(threads_) schedule(static) reduction(+ : dv2, v2)
      for (std::size_t f = 0; f < fluid_idx_.size(); ++f) {
        const std::size_t i = fluid_idx_[f];
        const Vec3 d = P_.v[i] - v_picard_[f];
        dv2 += dot(d, d);
        v2 += dot(P_.v[i], P_.v[i]);
      }
      if (dv2 <= picard_tol * picard_tol * v2) break;
    }
  }
  ++s.steps;
  s.picard_passes += passes;
  s.max_picard_passes = std::max(s.max_picard_passes, passes);
  s.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st.converged) {
    diag_ = Diagnostic{steps_ + 1, t_ + dt, -1, "viscous_solve_residual", st.residual,
                       "CG converges to " + std::to_string(cfg_.material.solver_tolerance) + " within " +
                           std::to_string(cfg_.material.solver_max_iterations) + " iterations"};
    return false;
  }
  const bool store_guess = guess != InitialGuess::Explicit;  // (the solve converged: checked above)
  if (keep_prev) dv_prev_.resize(nf);
  std::size_t first = P_.size();
#pragma omp parallel num_threads(threads_) reduction(min : first)
  {
    for_each_fluid_slot([&](std::size_t f) {
      const std::size_t i = fluid_idx_[f];
      const Vec3 dv = P_.v[i] - v_explicit_[f];
      if (keep_prev) dv_prev_[f] = dv_last_[f];
      if (store_guess) dv_last_[f] = dv;
      P_.x[i] = search_.wrap(P_.x[i] + (0.5 * dt) * dv);
    });
    first = first_bad();  // (the solve wrote the velocities of every fluid slot: after its region's barrier)
  }
  bad = first;
  dv_prev_ok_ = keep_prev;
  return true;
}

}  // namespace snowsph
