#include "snowsph/simulation.hpp"

#include <algorithm>
#include <numeric>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "phase_clock.hpp"
#include "snowsph/physics.hpp"

namespace snowsph {

std::string Diagnostic::message() const {
  std::ostringstream s;
  // The value to 9 digits: a coordinate just past the domain's edge (-0.2000004 against -0.2) must not print
  // as the edge itself.
  s << quantity << " = " << std::setprecision(9) << value << std::setprecision(6) << " violates " << limit
    << " at step " << step << ", t = " << time << " s";
  if (particle >= 0) s << ", particle " << particle;
  return s.str();
}

using detail::PhaseClock;

namespace {
constexpr int kReorderInterval = 25;   // least steps between renumberings along the cell order
constexpr int kLossWait = 25;          // most steps lost fluid waits for a list build before one is forced
constexpr double kSkinFraction = kNeighborSkinFraction;

// a <- a[order]; order may be shorter than a (particles left out are removed).
template <class T>
void permute(std::vector<T>& a, const std::vector<std::uint32_t>& order, std::vector<T>& scratch) {
  scratch.resize(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) scratch[k] = a[order[k]];
  a.swap(scratch);
}

// The same when only the fluid, numbered first, is renumbered: a[0 .. nf_old) holds the fluid, the rest the
// walls, already in order. fluid_order lists the old slots of the fluid kept; the walls stay where they are,
// or move down as one block when fluid was removed.
template <class T>
void permute_fluid(std::vector<T>& a, const std::vector<std::uint32_t>& fluid_order, std::size_t nf_old,
                   std::vector<T>& scratch) {
  const std::size_t nf = fluid_order.size();
  scratch.resize(nf);
  for (std::size_t k = 0; k < nf; ++k) scratch[k] = a[fluid_order[k]];
  if (nf != nf_old) {
    std::move(a.begin() + static_cast<std::ptrdiff_t>(nf_old), a.end(), a.begin() + static_cast<std::ptrdiff_t>(nf));
    a.resize(a.size() - (nf_old - nf));
  }
  std::copy(scratch.begin(), scratch.end(), a.begin());
}

}  // namespace

Simulation::Simulation(const SolverConfig& cfg, Particles initial, int threads)
    : cfg_(cfg),
      kernel_(cfg.h(), cfg.dim),
      search_(2.0 * cfg.h() * (1.0 + kSkinFraction), cfg.domain, cfg.periodic, cfg.dim),
      scan_(2.0 * cfg.h()),
      P_(std::move(initial)),
      threads_(std::max(1, threads)),
      split_(threads_),
      busy_(static_cast<std::size_t>(threads_), 0.0),
      B_(cfg.tait_B()),
      c0_(cfg.c0()) {
  if (!(c0_ > 0)) throw std::invalid_argument("sound speed c0 must be positive (gravity and depth both zero?)");
  moved_t_.resize(static_cast<std::size_t>(threads_));
  if (cfg.neighbors == NeighborStorage::CellScan && cfg.material.viscous())
    throw std::invalid_argument("neighbors = cell_scan needs an inviscid material: the viscous terms walk a stored list");
  if (!cfg.material.viscous()) {
    // Only the viscous terms' no-slip velocity reads a wall's normal and depth (particles.hpp).
    P_.wall_normal = {};
    P_.wall_depth = {};
  }
  n_fluid_ = P_.count(Kind::Fluid);
  dt_stats_.min = std::numeric_limits<double>::infinity();
  skin_ = 2.0 * cfg.h() * kSkinFraction;
  // The float rounding of a position's offset from the domain's corner (x_built_): half an ulp of the largest
  // extent, 2^-24 of it, per axis; doubled for positions a little outside and for the double sum that undoes
  // the offset. 3.7e-7 m on the 1.8-m dam-break tank, against a skin of 1.1e-3 m.
  {
    const Vec3 ext = cfg.domain.max - cfg.domain.min;
    built_round_ = 2.0 * std::sqrt(3.0) * std::ldexp(std::max({ext.x, ext.y, ext.z}), -24);
  }
  viscous_solver_.set_preconditioner(cfg.material.solver_preconditioner);
  viscous_solver_.set_refactor_interval(cfg.material.solver_refactor_interval);
  viscous_solver_.set_no_slip_ratio_max(cfg.material.no_slip_ratio_max());
  viscous_solver_.set_blocks(1);  // one factor: 2 blocks cost iterations and gained no time (docs/validation.md)
  for (auto& x : P_.x) x = search_.wrap(x);
  passive_.resize(P_.size());
  for (std::size_t i = 0; i < P_.size(); ++i) passive_[i] = P_.kind[i] != Kind::Fluid;
  update_neighbors(true, true);
}

Simulation::Moved Simulation::merged_moved() const {
  Moved m = moved_t_[0];
  for (int t = 1; t < moved_team_; ++t) m.merge(moved_t_[static_cast<std::size_t>(t)]);
  return m;
}

void Simulation::update_neighbors(bool allow_reorder, bool force, const Moved* moved) {
  PhaseClock timer{phase_.neighbors};
  if (!force && moved_known()) {
    // The list stays complete while no pair can have closed in by more than the skin: verlet_list_holds()
    // (neighbor_search.hpp), with the walls fixed. The cell scan keeps the plain rule |d| <= skin/2: it scans
    // within 2h + skin/2 of a point's current position, so each of its partners may have moved skin/2 only.
    // Renumbering is only allowed at the start of a step, yet most rebuilds fall inside it (after the
    // predictor, or before the implicit solve), so an implicit run would never renumber after step 0 and its
    // memory order would decay. When a renumbering is due, the limits are halved: the rebuild comes a little
    // early, at a step start.
    // x_built_ is float: each position there is within built_round_ of the true one, so a pair computed to
    // have closed in by lim - 2 built_round_ has closed in by lim at most (the rule stays a bound).
    const bool reorder_due = allow_reorder && steps_ - last_reorder_step_ >= kReorderInterval;
    const double lim = (reorder_due ? 0.5 : 1.0) * skin_ - 2.0 * built_round_;
    const std::size_t nf = fluid_idx_.size();
    if (!moved) {
#pragma omp parallel num_threads(threads_)
      {
        Moved m;
        for_each_fluid_slot([&](std::size_t f) { m.add(moved_since_build(f)); });
        keep_moved(m);
      }
    }
    const Moved m = moved ? *moved : merged_moved();
    const bool valid = cfg_.neighbors == NeighborStorage::CellScan
                           ? m.d2 <= 0.25 * lim * lim
                           : nf == 0 || verlet_list_holds(m.d2, m.hi - m.lo, lim);
    if (valid) return;
  }
  bool renumbered = false;
  // Renumbered when due, and whenever fluid is lost: the renumbering is what removes it (step()).
  if (allow_reorder && (steps_ - last_reorder_step_ >= kReorderInterval || lost_since_step_ >= 0)) {
    reorder_by_cell();
    last_reorder_step_ = steps_;
    renumbered = true;
  }
  const std::size_t nb = P_.size();
  if (cfg_.skip_unreached_boundary) {
    // Bin only the fluid and the boundary particles some fluid can reach before the next build. Within a
    // step (predictor -> corrector) the set only grows, so a particle's update is never cut in half; a
    // newly reached one starts the step from its current state, as it would have with nothing skipped.
    const bool mid_step = !allow_reorder && !renumbered && bin_mask_.size() == nb;
    if (mid_step) previous_mask_.swap(bin_mask_);  // kept, no allocation: the buffers trade places
    search_.mark_reachable(P_.x, fluid_mask_, bin_mask_, threads_);
    if (mid_step)
      for (std::size_t i = 0; i < nb; ++i) {
        if (previous_mask_[i]) { bin_mask_[i] = 1; continue; }
        if (bin_mask_[i] && rho0_.size() == nb) rho0_[i] = P_.rho[i];
      }
    search_.update(P_.x, &bin_mask_, threads_);
  } else {
    bin_mask_.assign(nb, 1);
    search_.update(P_.x, nullptr, threads_);
  }
  if (cfg_.neighbors == NeighborStorage::CellScan) {
    scan_.rebin(search_, fluid_mask_);
    scan_buf_.resize(static_cast<std::size_t>(threads_));
    // Zeroed at each rebin: a row's last block reads the buffer's entries past the row (their mass lanes are
    // zeroed), which must name particles that exist; an earlier row's may not once lost fluid has left.
    for (auto& b : scan_buf_) b.assign(scan_.capacity(), 0u);
  } else {
    search_.find_neighbors(P_.x, nl_, threads_, nullptr, &passive_);
  }
  active_.clear();
  for (std::size_t i = 0; i < nb; ++i)
    if (bin_mask_[i]) active_.push_back(static_cast<std::uint32_t>(i));
  // The positions the list was built at: the fluid's only (walls do not move, and only the fluid is checked).
  const std::size_t nf = fluid_idx_.size();
  x_built_.resize(nf);
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t f = 0; f < nf; ++f) {
    const Vec3 r = P_.x[fluid_idx_[f]] - cfg_.domain.min;
    x_built_[f] = {static_cast<float>(r.x), static_cast<float>(r.y), static_cast<float>(r.z)};
  }
  ++list_builds_;
}

void Simulation::reorder_by_cell() {
  // After the first renumbering the walls lie behind the fluid in cell order, and they do not move: then only
  // the fluid is binned and gathered (the walls are 87 % of the Kato flume's particles), and the order is
  // the one binning everyone would give (the sort is stable and the walls' cells are those of last time).
  const bool walls_in_order = fluid_mask_.size() == P_.size();  // (set by the last renumbering)
  search_.update(P_.x, walls_in_order ? &fluid_mask_ : nullptr, threads_);
  // The fluid first, then the walls, each in cell order: fluid slot f is particle f (fluid_idx_ is 0, 1, ...),
  // so what only the fluid needs (the solve's vectors, its guesses) is a prefix of the particle numbering,
  // and the fluid's fields are contiguous. Each kind keeps its cell order, so a row's fluid and wall partners
  // come in the same order as with the two kinds interleaved (the sums are the same). Fluid that fell off
  // the flume (the loss rule) leaves the simulation here; its mass is kept in the balance.
  const std::vector<std::uint32_t>& cells = search_.cell_order();
  std::vector<std::uint32_t> order;  // (a copy: update() below would overwrite the search's)
  order.reserve(cells.size());
  for (const std::uint32_t i : cells) {
    if (P_.kind[i] != Kind::Fluid) continue;
    if (cfg_.loss.enabled && cfg_.loss.lost(P_.x[i])) {
      ++lost_count_;
      lost_mass_ += P_.mass[i];
      continue;
    }
    order.push_back(i);
  }
  const std::size_t nf_kept = order.size();
  lost_since_step_ = -1;  // every lost particle has left
  if (!walls_in_order)
    for (const std::uint32_t i : cells)
      if (P_.kind[i] != Kind::Fluid) order.push_back(i);
  std::vector<Vec3> sv;
  std::vector<double> sd;
  std::vector<Kind> sk;
  std::vector<std::uint32_t> su;
  const auto each = [&](auto&& f) {
    f(P_.x, sv); f(P_.v, sv); f(P_.rho, sd); f(P_.mass, sd); f(P_.kind, sk); f(P_.id, su);
    if (!P_.wall_normal.empty()) { f(P_.wall_normal, sv); f(P_.wall_depth, sd); }  // (dropped when inviscid)
  };
  const std::size_t nf_old = n_fluid_;
  if (walls_in_order) each([&](auto& a, auto& scratch) { permute_fluid(a, order, nf_old, scratch); });
  else each([&](auto& a, auto& scratch) { permute(a, order, scratch); });
  if (dv_last_.size() == n_fluid_ && dv_numbering_ == numbering_) {
    // The viscous solve's initial guesses follow their particles. They are per fluid slot, and the old
    // numbering was fluid-first too, so the kept fluid's old indices (order's first nf_kept) are their slots.
    order.resize(nf_kept);  // (the walls' part is not needed after this)
    permute(dv_last_, order, sv);
    if (dv_prev_ok_) permute(dv_prev_, order, sv);
    dv_numbering_ = numbering_ + 1;
  } else {
    dv_prev_ok_ = false;
  }
  // The masks and the fluid's indices follow from the order: particles [0, nf_kept) are the fluid.
  const auto nfk = static_cast<std::ptrdiff_t>(nf_kept);
  passive_.assign(P_.size(), 1);
  std::fill(passive_.begin(), passive_.begin() + nfk, std::uint8_t{0});
  fluid_mask_.assign(P_.size(), 0);
  std::fill(fluid_mask_.begin(), fluid_mask_.begin() + nfk, std::uint8_t{1});
  fluid_idx_.resize(nf_kept);
  std::iota(fluid_idx_.begin(), fluid_idx_.end(), std::uint32_t{0});
  n_fluid_ = nf_kept;
  bin_mask_.clear();
  ++numbering_;  // the viscous solver's factor, in the old numbering, is now void
}

double Simulation::pressure(std::size_t i) const {
  const double r = P_.is_fluid(i) ? P_.rho[i] : std::max(P_.rho[i], cfg_.rho0);
  return physics::tait_pressure(r, cfg_.rho0, B_, cfg_.gamma);
}

std::vector<double> Simulation::pressure() const {
  std::vector<double> p(P_.size());
  for (std::size_t i = 0; i < P_.size(); ++i) p[i] = pressure(i);
  return p;
}

// A boundary particle's mu_eq is never used (and not always evaluated): 0. The fluid always takes part.
double Simulation::viscosity(std::size_t i) const {
  return mu_.size() == P_.size() && P_.is_fluid(i) ? mu_[i] : 0.0;
}

std::vector<double> Simulation::viscosity() const {
  std::vector<double> mu(P_.size());
  for (std::size_t i = 0; i < P_.size(); ++i) mu[i] = viscosity(i);
  return mu;
}

double Simulation::mean_neighbors() {
  const double r2 = 4.0 * kernel_.h() * kernel_.h();
  if (cfg_.neighbors == NeighborStorage::CellScan && n_fluid_ > 0) {
    // The scan at the positions as they are now (it held the last evaluation's; the next evaluation refreshes
    // it again). A scan of its own would cost 13 B per particle, at the end of a run, its memory peak.
    std::vector<std::uint32_t> buf(scan_.capacity());
    scan_.refresh(P_.x, threads_);
    std::size_t s = 0;
    for (const std::uint32_t i : fluid_idx_) {
      const std::size_t m = scan_.neighbors(i, P_.x[i], false, buf.data());
      for (std::size_t k = 0; k < m; ++k) {
        const Vec3 d = search_.displacement(P_.x[i], P_.x[buf[k]]);
        s += dot(d, d) < r2;
      }
    }
    return static_cast<double>(s) / static_cast<double>(n_fluid_);
  }
  if (nl_.offset.size() != P_.size() + 1 || n_fluid_ == 0) return 0;
  std::size_t s = 0;
  for (std::size_t i = 0; i < P_.size(); ++i)
    if (P_.is_fluid(i))
      for (auto k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
        const Vec3 d = search_.displacement(P_.x[i], P_.x[nl_.index[k]]);
        s += dot(d, d) < r2;
      }
  return static_cast<double>(s) / static_cast<double>(n_fluid_);
}

bool Simulation::step(double max_dt) {
  if (diag_) return false;
  PhaseClock timer{phase_.step};
  // Lost fluid (the loss rule) leaves at the next list build that starts a step, which renumbers for it
  // (update_neighbors); a build is forced when the rule first found fluid lost kLossWait steps ago. Until
  // then it falls on, loss_depth below the surface and out of the flow's reach, and the flume's metrics count
  // it off the flume (on_flume()). Before session 22 each step that found fluid lost forced a build at once:
  // on the Kato A paper flume that was about 2,400 of the 4,300 builds up to 1.55 s. Over 0.35-0.6 s the step
  // is now 25-30 % faster, with half the builds (docs/performance-log.md, session 22).
  // One loop for the loss rule and the list's check (until session 24 the first was serial and the second a
  // parallel region of its own).
  bool lost = false;
  const bool loss = cfg_.loss.enabled, known = moved_known();
#pragma omp parallel num_threads(threads_) reduction(|| : lost)
  {
    Moved m;
    for_each_fluid_slot([&](std::size_t f) {
      if (loss && !lost) lost = cfg_.loss.lost(P_.x[fluid_idx_[f]]);
      if (known) m.add(moved_since_build(f));
    });
    keep_moved(m);
  }
  if (lost && lost_since_step_ < 0) lost_since_step_ = steps_;
  const Moved moved_at_start = merged_moved();
  update_neighbors(true, lost && steps_ - lost_since_step_ >= kLossWait, known ? &moved_at_start : nullptr);
  const std::size_t n = P_.size();
  RateMaxima maxima;
  evaluate(cfg_.material.treatment != ViscosityTreatment::Implicit, &maxima);

  // Time step from the rates at t^n (the largest |v| and |a| from the pass, where it gave them).
  double vmax = maxima.v, amax = maxima.a;
  const std::size_t nf = fluid_idx_.size();
  if (!maxima.set) {
#pragma omp parallel num_threads(threads_) reduction(max : vmax, amax)
    for_each_fluid_slot([&](std::size_t f) { add_rate_maxima(f, vmax, amax); });
    vmax = std::sqrt(vmax);
    amax = std::sqrt(amax);
  }
  const double h = kernel_.h();
  const double inf = std::numeric_limits<double>::infinity();
  // The largest viscosity at t^n (mu_eq is at most the cap); the implicit treatment has no viscous bound.
  const bool implicit = cfg_.material.treatment == ViscosityTreatment::Implicit;
  const double nu = implicit ? 0.0 : mu_max_ / cfg_.rho0;
  // The Courant number scales the acoustic and force limits only; the viscous limit is Morris et al.'s
  // (1997) explicit-diffusion bound 0.125 h^2/nu as they give it (it was scaled by C too before; the explicit
  // Poiseuille and Bingham runs give the same errors at the 5x larger step, docs/validation.md).
  const double limits[3] = {cfg_.cfl * h / (c0_ + vmax), amax > 0 ? cfg_.cfl * std::sqrt(h / amax) : inf,
                            nu > 0 ? 0.125 * h * h / nu : inf};
  const int which = static_cast<int>(std::min_element(limits, limits + 3) - limits);
  const double dt_limit = limits[which];
  const double dt = std::min(dt_limit, max_dt);
  if (!(dt > 1e-12 * std::max(1.0, t_)) || !std::isfinite(dt)) {
    diag_ = Diagnostic{steps_, t_, -1, "time_step", dt, "dt > 1e-12 s (time step collapsed)"};
    return false;
  }

  // Predictor (eq 36-37): half step with the rates at t^n.
  // Only the particles taking part are saved and advanced (skipped boundary particles do not change).
  // Density for everyone taking part, by index; positions and velocities for the fluid, by fluid slot.
  x0_.resize(nf); v0_.resize(nf); rho0_.resize(n);
  const double hdt = 0.5 * dt;
#pragma omp parallel num_threads(threads_)
  {
    for_each_active([&](std::size_t i) {
      rho0_[i] = P_.rho[i];
      P_.rho[i] = rho0_[i] + hdt * drho_[i];
    });
    Moved m;  // (the list's check after the half step, in this loop: moved_known() holds after the build above)
    for_each_fluid_slot([&](std::size_t f) {
      const std::size_t i = fluid_idx_[f];
      x0_[f] = P_.x[i]; v0_[f] = P_.v[i];
      P_.x[i] = search_.wrap(x0_[f] + hdt * v0_[f]);
      P_.v[i] = v0_[f] + hdt * accel(i);
      m.add(moved_since_build(f));
    });
    keep_moved(m);
  }
  const Moved moved_at_half = merged_moved();
  update_neighbors(false, false, &moved_at_half);
  evaluate();
  // Corrector (eq 38) and the full step x^{n+1} = 2 x^{n+1/2} - x^n (eq 39), likewise v and rho.
  // (active_ may have grown with the half-step's list: for_each_active() takes it as it is now)
  // (With the implicit solve the state is checked after it, in its last loop.)
  const bool solve = implicit && cfg_.material.viscous();
  const SolveInputs in = solve ? solve_inputs() : SolveInputs{};
  std::size_t bad = n;
#pragma omp parallel num_threads(threads_) reduction(min : bad)
  {
    for_each_active([&](std::size_t i) {
      const double rho_half = rho0_[i] + hdt * drho_[i];
      P_.rho[i] = 2.0 * rho_half - rho0_[i];
      if (passive_[i]) P_.rho[i] = std::max(P_.rho[i], cfg_.rho0);  // walls never pull (see evaluate())
    });
    for_each_fluid_slot([&](std::size_t f) {
      const std::size_t i = fluid_idx_[f];
      const Vec3 v_half = v0_[f] + hdt * accel(i);
      const Vec3 x_half = x0_[f] + hdt * v_half;
      P_.v[i] = 2.0 * v_half - v0_[f];
      P_.x[i] = search_.wrap(2.0 * x_half - x0_[f]);
      if (!solve) return;
      v_explicit_[f] = P_.v[i];
      if (in.extrapolate) dv_guess_[f] = 2.0 * dv_last_[f] - dv_prev_[f];
    });
    if (!solve) bad = first_bad();
  }

  if (solve && !viscous_step(dt, in, bad)) {
    restore_step_start();
    update_neighbors(false, true);
    return false;
  }

  const double t_new = t_ + dt;
  if (!check(steps_ + 1, t_new, bad)) {
    // Roll back so that only finite, in-bounds states are ever visible.
    restore_step_start();
    update_neighbors(false, true);  // the list must match the restored state
    return false;
  }
  t_ = t_new;
  ++steps_;
  last_dt_ = dt;
  dt_stats_.min = std::min(dt_stats_.min, dt_limit);  // (the limits' smallest, not a shortened last step)
  dt_stats_.max = std::max(dt_stats_.max, dt);
  dt_stats_.sum += dt;
  ++dt_stats_.governed[which];
  active_boundary_sum_ += static_cast<std::int64_t>(active_boundary());
  active_boundary_max_ = std::max(active_boundary_max_, active_boundary());
  return true;
}

void Simulation::restore_step_start() {
  for (const std::uint32_t i : active_) P_.rho[i] = rho0_[i];
  for (std::size_t f = 0; f < fluid_idx_.size(); ++f) {
    P_.x[fluid_idx_[f]] = x0_[f];
    P_.v[fluid_idx_[f]] = v0_[f];
  }
}

std::size_t Simulation::first_bad() const {
  const std::size_t n = P_.size();
  const double lo = cfg_.density_ratio_min, hi = cfg_.density_ratio_max;
  const Box& D = cfg_.domain;
  std::size_t bad = n;
  for_each_active([&](std::size_t i) {
    if (!std::isfinite(P_.rho[i])) { bad = std::min(bad, i); return; }
    if (!P_.is_fluid(i)) return;
    const double q = P_.rho[i] / cfg_.rho0;
    const Vec3& x = P_.x[i];
    const bool inside = x.x >= D.min.x && x.x <= D.max.x && x.y >= D.min.y && x.y <= D.max.y &&
                        (cfg_.dim == 2 || (x.z >= D.min.z && x.z <= D.max.z));
    if (!isfinite(P_.v[i]) || !isfinite(x) || !(q >= lo && q <= hi) || !inside) bad = std::min(bad, i);
  });
  return bad;
}

bool Simulation::check(std::int64_t step, double t, std::size_t bad) {
  const std::size_t n = P_.size();
  const double lo = cfg_.density_ratio_min, hi = cfg_.density_ratio_max;
  if (bad == n) return true;
  // Describe the first offending particle (lowest index: the same whatever the thread count).
  const std::size_t i = bad;
  Diagnostic d{step, t, static_cast<std::int64_t>(P_.id[i]), "", 0, ""};
  const double q = P_.rho[i] / cfg_.rho0;
  if (!std::isfinite(P_.rho[i])) { d.quantity = "density"; d.value = P_.rho[i]; d.limit = "finite"; }
  else if (!isfinite(P_.v[i])) { d.quantity = "velocity"; d.value = norm(P_.v[i]); d.limit = "finite"; }
  else if (!isfinite(P_.x[i])) { d.quantity = "position"; d.value = norm(P_.x[i]); d.limit = "finite"; }
  else if (!(q >= lo && q <= hi)) {
    d.quantity = "density_ratio"; d.value = q;
    d.limit = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  } else {
    // The coordinate that left the box, with that axis's bounds (before session 29: |x| and "inside the
    // domain box", which named neither the axis nor the side).
    const Box& D = cfg_.domain;
    int a = 0;
    for (int b = 0; b < cfg_.dim; ++b)
      if (P_.x[i][b] < D.min[b] || P_.x[i][b] > D.max[b]) { a = b; break; }
    const auto num = [](double v) { std::ostringstream o; o << v; return o.str(); };
    d.quantity = "position"; d.value = P_.x[i][a];
    d.limit = std::string(1, "xyz"[a]) + " in [" + num(D.min[a]) + ", " + num(D.max[a]) +
              "] m (the domain box: the particle escaped)";
  }
  diag_ = d;
  return false;
}

double Simulation::kinetic_energy() const {
  double e = 0;
  for (std::size_t i = 0; i < P_.size(); ++i)
    if (P_.is_fluid(i)) e += 0.5 * P_.mass[i] * dot(P_.v[i], P_.v[i]);
  return e;
}
double Simulation::max_speed() const {
  double s = 0;
  for (std::size_t i = 0; i < P_.size(); ++i)
    if (P_.is_fluid(i)) s = std::max(s, norm(P_.v[i]));
  return s;
}
std::pair<double, double> Simulation::density_ratio_range() const {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < P_.size(); ++i)
    if (P_.is_fluid(i)) { lo = std::min(lo, P_.rho[i] / cfg_.rho0); hi = std::max(hi, P_.rho[i] / cfg_.rho0); }
  if (lo > hi) lo = hi = 1.0;
  return {lo, hi};
}
double Simulation::total_mass() const {
  double s = 0;
  for (std::size_t i = 0; i < P_.size(); ++i)
    if (P_.is_fluid(i)) s += P_.mass[i];
  return s;
}

}  // namespace snowsph
