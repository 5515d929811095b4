#include "snowsph/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace snowsph {

NamedValues case_metrics(const Simulation& sim, const CaseMetrics& spec) {
  NamedValues out;
  const auto& P = sim.particles();
  const double dx = sim.config().dx;
  if (spec.front.enabled) {
    double f = -1e300;
    for (std::size_t i = 0; i < P.size(); ++i)
      if (P.is_fluid(i)) f = std::max(f, P.x[i][spec.front.axis] - spec.front.origin);
    const double front = f > -1e299 ? f + 0.5 * dx : 0.0;
    out.emplace_back("front_m", front);
    out.emplace_back("front_Z", front / spec.front.scale);
  }
  if (spec.column_height.enabled) {
    const auto& c = spec.column_height;
    const int up = sim.config().dim - 1;
    double top = -1e300;
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (!P.is_fluid(i)) continue;
      const double s = P.x[i][c.axis];
      if (s >= c.at && s <= c.at + c.band) top = std::max(top, P.x[i][up]);
    }
    const double height = top > -1e299 ? top + 0.5 * dx - c.base : 0.0;
    out.emplace_back("column_height_m", height);
    out.emplace_back("column_height_H", height / c.scale);
  }
  return out;
}

NamedValues series_row(const Simulation& sim, const CaseMetrics& spec) {
  const auto [lo, hi] = sim.density_ratio_range();
  NamedValues row{{"t_s", sim.time()},
                  {"dt_s", sim.last_dt()},
                  {"steps", static_cast<double>(sim.steps())},
                  {"kinetic_energy_J", sim.kinetic_energy()},
                  {"max_speed_m_s", sim.max_speed()},
                  {"density_ratio_min", lo},
                  {"density_ratio_max", hi}};
  for (auto& kv : case_metrics(sim, spec)) row.push_back(std::move(kv));
  return row;
}

}  // namespace snowsph
