// Case metrics measured on the particle state (front position, column height) and the per-row series.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "snowsph/scene.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph {

using NamedValues = std::vector<std::pair<std::string, double>>;  // ordered name -> value, SI units

// The scene's own metrics at the current state, e.g. {"front_m", ...}, {"front_Z", ...}.
NamedValues case_metrics(const Simulation& sim, const CaseMetrics& spec);

// One series.csv row: t, dt, steps, kinetic energy, max speed, density ratio range, then case metrics.
NamedValues series_row(const Simulation& sim, const CaseMetrics& spec);

}  // namespace snowsph
