#include "snowsph/stability_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace snowsph {

StabilityMonitor::StabilityMonitor(const SolverConfig& cfg, StabilityLimits limits)
    : cfg_(cfg), lim_(limits), c0_(cfg.c0()), B_(cfg.tait_B()) {}

// u(rho) = int_rho0^rho P(r)/r^2 dr with P = B ((r/rho0)^gamma - 1):
//   u = B/rho0 [ (q^(gamma-1) - 1)/(gamma-1) + 1/q - 1 ],  q = rho/rho0  (gamma = 1: ln q in the first term).
// u >= 0 with its minimum 0 at rho0; for small q - 1 = e it is c0^2 e^2 / 2.
double StabilityMonitor::elastic_energy(double rho) const {
  const double q = rho / cfg_.rho0, g = cfg_.gamma;
  const double first = g == 1.0 ? std::log(q) : (std::pow(q, g - 1.0) - 1.0) / (g - 1.0);
  return B_ / cfg_.rho0 * (first + 1.0 / q - 1.0);
}

void StabilityMonitor::warn(const std::string& quantity, double value, double limit, const std::string& message,
                            double time, std::int64_t step, bool worse_is_lower) {
  for (auto& w : warnings_)
    if (w.quantity == quantity) {
      ++w.samples;
      if (worse_is_lower ? value < w.worst_value : value > w.worst_value) {
        w.worst_value = value;
        w.worst_time = time;
      }
      return;
    }
  warnings_.push_back({quantity, time, step, value, limit, message, 1, value, time});
}

void StabilityMonitor::sample(const Particles& P, double time, std::int64_t step) {
  const Vec3 g = cfg_.gravity;
  const std::size_t n = P.size();
  // The axes on which a periodic wrap would look like a jump in potential energy: periodic, with gravity along.
  int wrap_axis[3];
  std::size_t nw = 0;
  for (int a = 0; a < cfg_.dim; ++a)
    if (cfg_.periodic[a] && g[a] != 0.0) wrap_axis[nw++] = a;
  if (!started_) {
    std::uint32_t top = 0;
    for (std::size_t i = 0; i < n; ++i) top = std::max(top, P.id[i]);
    e_prev_.assign(static_cast<std::size_t>(top) + 1, 0.0);
    x_wrap_.assign((static_cast<std::size_t>(top) + 1) * nw, 0.0);
  }
  // Energy change since the last sample, particle by particle (every particle present now was present then:
  // particles only ever leave).
  double dE = 0, ke = 0, u_total = 0, mass = 0, vmax = 0;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  bool finite = true;
  for (std::size_t i = 0; i < n; ++i) {
    const bool fluid = P.is_fluid(i);
    const double rho = fluid ? P.rho[i] : std::max(P.rho[i], cfg_.rho0);  // walls as the EOS sees them
    const double u = P.mass[i] * elastic_energy(rho);
    const double k = fluid ? 0.5 * P.mass[i] * dot(P.v[i], P.v[i]) : 0.0;
    const double pe = fluid ? -P.mass[i] * dot(g, P.x[i]) : 0.0;  // PE = -m g.x; walls do not move
    const std::uint32_t id = P.id[i];
    double* xw = x_wrap_.data() + static_cast<std::size_t>(id) * nw;
    if (started_) {
      dE += k + u + pe - e_prev_[id];
      if (fluid)
        for (std::size_t q = 0; q < nw; ++q) {
          // The move is the minimum image of the coordinate's change: a wrap by L took m g_a L of PE away.
          const int a = wrap_axis[q];
          const double L = cfg_.domain.max[a] - cfg_.domain.min[a];
          dE += P.mass[i] * g[a] * L * std::round((P.x[i][a] - xw[q]) / L);
        }
    }
    finite = finite && std::isfinite(k) && std::isfinite(u) && isfinite(P.x[i]);
    e_prev_[id] = k + u + pe;
    for (std::size_t q = 0; q < nw; ++q) xw[q] = P.x[i][wrap_axis[q]];
    ke += k;
    u_total += u;
    if (fluid) {
      mass += P.mass[i];
      vmax = std::max(vmax, norm(P.v[i]));
      lo = std::min(lo, P.rho[i] / cfg_.rho0);
      hi = std::max(hi, P.rho[i] / cfg_.rho0);
    }
  }
  if (lo > hi) lo = hi = 1.0;  // no fluid left
  finite = finite && std::isfinite(dE);
  if (!started_) { mass_ = mass; started_ = true; }
  energy_ += finite ? dE : 0.0;
  energy_min_ = std::min(energy_min_, energy_);
  u_max_ = std::max(u_max_, finite ? u_total : 0.0);
  StabilityStats& s = stats_;
  ++s.samples;
  if (finite) s.max_kinetic_energy = std::max(s.max_kinetic_energy, ke);
  s.energy_change = energy_;
  // The scale the growth is judged against: the largest kinetic plus elastic energy seen so far, but at least
  // the work of lifting all the snow by one particle spacing (or, without gravity, of compressing it by
  // 0.1 %), so that a body at rest is not held to rounding noise.
  s.energy_scale = std::max({s.max_kinetic_energy + u_max_, mass_ * cfg_.g_magnitude() * cfg_.dx,
                             0.5 * mass_ * c0_ * c0_ * 1e-6});
  growth_ = energy_ - energy_min_;
  s.max_energy_growth = std::max(s.max_energy_growth, growth_);

  mach_ = finite && c0_ > 0 ? vmax / c0_ : 0.0;
  if (!finite) {
    warn("non_finite", 0, 0, "a sampled statistic (energy, speed or density) is not finite", time, step);
    return;
  }
  s.max_mach = std::max(s.max_mach, mach_);
  s.density_ratio_min = std::min(s.density_ratio_min, lo);
  s.density_ratio_max = std::max(s.density_ratio_max, hi);

  std::ostringstream m;
  if (mach_ > lim_.mach) {
    m << "max speed " << vmax << " m/s is Mach " << mach_ << " of c0 = " << c0_
      << " m/s (above " << lim_.mach << "): the weakly-compressible assumption no longer holds";
    warn("mach", mach_, lim_.mach, m.str(), time, step);
  }
  const double hi_warn = 1.0 + lim_.density_margin * (cfg_.density_ratio_max - 1.0);
  const double lo_warn = 1.0 - lim_.density_margin * (1.0 - cfg_.density_ratio_min);
  if (hi > hi_warn) {
    m.str("");
    m << "rho/rho0 = " << hi << " is close to the stop bound density_ratio_max = " << cfg_.density_ratio_max;
    warn("density_ratio_max", hi, hi_warn, m.str(), time, step);
  }
  if (lo < lo_warn) {
    m.str("");
    m << "rho/rho0 = " << lo << " is close to the stop bound density_ratio_min = " << cfg_.density_ratio_min;
    warn("density_ratio_min", lo, lo_warn, m.str(), time, step, true);
  }
  const double tol = lim_.energy_growth_fraction * s.energy_scale;
  if (growth_ > tol) {
    m.str("");
    m << "mechanical energy (kinetic + potential + elastic) rose " << growth_ << " J above its minimum, more than "
      << lim_.energy_growth_fraction * 100 << " % of the energy scale " << s.energy_scale
      << " J, with no forcing but gravity";
    warn("energy_growth", growth_, tol, m.str(), time, step);
  }
}

NamedValues StabilityMonitor::columns() const {
  return {{"mach", mach_}, {"energy_J", energy_}, {"energy_growth_J", growth_}};
}

}  // namespace snowsph
