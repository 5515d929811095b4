// The per-job error estimate of an avalanche run (scene key "error_estimate": true; docs/studies.md,
// docs/output-format.md "error_estimate"). After the run at the scene's dx, the same scene runs again at
// 2 dx and 4 dx (in 3-D about 1/16 and 1/256 of the cost: 1/8 the particles, half the steps, each halving),
// writing nothing; the run-outs and stop times at the three levels give their differences, the observed
// order p (convergence.hpp: three levels at ratio 2) and the Richardson estimate of the resolution-converged
// run-out. Used by `snowsph run` and by the service's workers, so both report the same object.
#pragma once
#include <nlohmann/json.hpp>

#include "snowsph/run.hpp"

namespace snowsph {

// summary.json's "error_estimate" object. `normalised`: the scene as parse_scene normalised it (the coarse
// levels are that scene with /resolution/dx doubled and quadrupled); `fine`: the run at the scene's dx;
// `opt`: its options (threads and cancel flag are reused; the coarse runs write no files). The fine run must
// have completed; a coarse level that is rejected, unstable or stopped is reported as such, with the order
// and the Richardson run-out null and the reason given.
nlohmann::json run_error_estimate(const nlohmann::json& normalised, const RunResult& fine, const RunOptions& opt);

}  // namespace snowsph
