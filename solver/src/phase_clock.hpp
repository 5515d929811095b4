// The phase timer of Simulation::phase_times(): adds the seconds between its construction and destruction to
// `total` (a few steady_clock reads per step). Internal to the solver library.
#pragma once
#include <chrono>

namespace snowsph::detail {

struct PhaseClock {
  using Clock = std::chrono::steady_clock;
  double& total;
  Clock::time_point t0 = Clock::now();
  ~PhaseClock() { total += std::chrono::duration<double>(Clock::now() - t0).count(); }
};

}  // namespace snowsph::detail
