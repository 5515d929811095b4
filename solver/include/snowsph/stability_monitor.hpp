// Run-time stability monitor: watches a Simulation at each output sample and records warnings for states
// that are still usable (Simulation::check stops the run only at hard bounds) but say the numerical model is
// leaving its range of validity (docs/stability.md):
//
//   mach            max fluid speed / c0 above 0.3: the weakly-compressible assumption (density changes of
//                   order Ma^2, i.e. about 1 %) no longer holds (Monaghan 1994; Abdelrazek et al. 2014 eq 30).
//   density_ratio   rho/rho0 of some fluid particle has gone 80 % of the way from 1 to a stop bound
//                   (stability.density_ratio_min / _max), so the run is close to being stopped.
//   energy_growth   the mechanical energy E = KE + PE + U (kinetic, gravitational, and the elastic energy
//                   stored by the Tait equation of state, walls included) rose above its running minimum by
//                   more than 5 % of the run's energy scale. Gravity is the only body force and every other
//                   term (artificial viscosity, the snow's viscosity, walls at rest) can only take energy out,
//                   so E must not grow: snow falling gains KE exactly as it loses PE, and compression stores
//                   energy in U that it may give back, but never more than went in.
//   non_finite      a sampled statistic is NaN/inf (cannot happen while Simulation::check holds; kept as a
//                   last line of defence so that no NaN goes into a summary unnoticed).
//
// The energy is accounted per particle (by id) between consecutive samples, over the particles present in
// both: snow removed by the loss rule takes its energy with it without looking like a gain, and a
// coordinate along gravity on a periodic axis is differenced with the minimum image, so a wrap is not a jump in PE.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "snowsph/metrics.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

struct StabilityLimits {
  double mach = 0.3;                 // warn above this max speed / c0
  double density_margin = 0.8;       // warn once rho/rho0 has covered this share of the way to a stop bound
  double energy_growth_fraction = 0.05;  // warn when E grows by more than this share of the energy scale
};

// One warning kind, raised the first time its limit was crossed; later samples over the limit are counted.
struct StabilityWarning {
  std::string quantity;      // "mach", "density_ratio_max", "density_ratio_min", "energy_growth", "non_finite"
  double time = 0;           // s, first sample over the limit
  std::int64_t step = 0;
  double value = 0;          // at that sample (energy_growth: J)
  double limit = 0;          // the warning threshold crossed (energy_growth: J, at that sample)
  std::string message;
  std::int64_t samples = 1;  // samples over the limit
  double worst_value = 0;    // most extreme value over the run, and when
  double worst_time = 0;     // s
};

// The run's extremes as the monitor saw them (at its samples).
struct StabilityStats {
  std::int64_t samples = 0;
  double max_mach = 0;
  double density_ratio_min = 1, density_ratio_max = 1;
  double max_kinetic_energy = 0;     // J
  double energy_change = 0;          // J, E(end) - E(start) over the particles that stayed
  double max_energy_growth = 0;      // J, largest rise of E above its running minimum
  double energy_scale = 0;           // J, the scale the growth is measured against (at the end)
};

class StabilityMonitor {
 public:
  explicit StabilityMonitor(const SolverConfig& cfg, StabilityLimits limits = {});

  // Samples the current state; call at every output row (and at the start). The particle form is the same
  // check on any state (tests feed it hand-made ones); particles may leave between samples, never arrive.
  void sample(const Simulation& sim) { sample(sim.particles(), sim.time(), sim.steps()); }
  void sample(const Particles& P, double time, std::int64_t step);
  // Columns for the series row of the last sample: mach, energy_J (E relative to the start), energy_growth_J.
  NamedValues columns() const;

  const std::vector<StabilityWarning>& warnings() const { return warnings_; }
  const StabilityStats& stats() const { return stats_; }
  // Elastic energy per unit mass stored at density rho by the Tait EOS (eq 29): u = int_rho0^rho P/r^2 dr, J/kg.
  double elastic_energy(double rho) const;

 private:
  void warn(const std::string& quantity, double value, double limit, const std::string& message, double time,
            std::int64_t step, bool worse_is_lower = false);

  SolverConfig cfg_;
  StabilityLimits lim_;
  double c0_, B_;
  // Per particle id, at the last sample: kinetic + elastic + potential energy (-m g.x, fluid only), J; and
  // the coordinates on the periodic axes that gravity has a component along (none in most scenes), m. The
  // whole position (24 B per particle) is not kept: the dam break at 10^6 particles needs 8 B.
  std::vector<double> e_prev_;
  std::vector<double> x_wrap_;
  bool started_ = false;
  double energy_ = 0, energy_min_ = 0;  // J, relative to the first sample
  double u_max_ = 0;                    // J, largest total elastic energy seen
  double mass_ = 0;                     // kg, fluid at the first sample
  double mach_ = 0, growth_ = 0;        // at the last sample
  StabilityStats stats_;
  std::vector<StabilityWarning> warnings_;
};

}  // namespace snowsph
