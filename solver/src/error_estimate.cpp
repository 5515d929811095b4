#include "snowsph/error_estimate.hpp"

#include <cmath>

#include "snowsph/convergence.hpp"
#include "snowsph/scene_json.hpp"

namespace snowsph {

namespace {

using nlohmann::json;

struct Level {
  double dx = 0;
  std::string status, message;
  std::optional<double> runout, stop;
  double wall = 0;
  std::size_t fluid = 0, boundary = 0;
  std::int64_t steps = 0;
};

json opt_json(const std::optional<double>& v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }

Level level_of(const RunResult& r, double dx) {
  Level l;
  l.dx = dx;
  l.status = to_string(r.status);
  if (r.diagnostic) l.message = r.diagnostic->message();
  else l.message = r.limit_message;
  if (r.avalanche) { l.runout = r.avalanche->runout_m; l.stop = r.avalanche->stop_time_s; }
  l.wall = r.wall_seconds;
  l.fluid = r.fluid_particles;
  l.boundary = r.boundary_particles;
  l.steps = r.steps;
  return l;
}

// The scene at factor x its dx, run writing nothing.
Level run_coarse(const json& normalised, double dx, const RunOptions& fine_opt) {
  json doc = normalised;
  doc["resolution"]["dx"] = dx;
  doc["error_estimate"] = false;
  const SceneLoad load = parse_scene(doc);
  if (!load.ok()) {
    Level l;
    l.dx = dx;
    l.status = "rejected";
    std::string m = format_violations(load.violations);
    while (!m.empty() && m.back() == '\n') m.pop_back();
    for (std::size_t p = 0; (p = m.find('\n', p)) != std::string::npos;) m.replace(p, 1, "; ");
    l.message = m;
    return l;
  }
  RunOptions opt;
  opt.threads = fine_opt.threads;
  opt.cancel = fine_opt.cancel;
  return level_of(run_scene(*load.scene, opt), dx);
}

}  // namespace

json run_error_estimate(const json& normalised, const RunResult& fine, const RunOptions& opt) {
  const double dx = normalised.at("resolution").at("dx").get<double>();
  std::vector<Level> L{level_of(fine, dx)};
  if (fine.status != RunStatus::Completed)
    return {{"levels", json::array()}, {"note", "not run: the run itself did not complete"}};
  for (double f : {2.0, 4.0}) {
    if (opt.cancel && opt.cancel->load()) break;
    L.push_back(run_coarse(normalised, f * dx, opt));
  }
  json levels = json::array();
  double extra = 0;
  for (std::size_t k = 0; k < L.size(); ++k) {
    levels.push_back({{"dx_m", L[k].dx}, {"status", L[k].status}, {"message", L[k].message},
                      {"runout_m", opt_json(L[k].runout)}, {"stop_time_s", opt_json(L[k].stop)},
                      {"wall_seconds", L[k].wall}, {"fluid_particles", L[k].fluid},
                      {"boundary_particles", L[k].boundary}, {"steps", L[k].steps}});
    if (k) extra += L[k].wall;
  }
  auto ok = [&](std::size_t k) { return k < L.size() && L[k].status == "completed" && L[k].runout; };
  auto diff = [&](const std::optional<double>& a, const std::optional<double>& b) {
    return a && b ? std::optional(*a - *b) : std::nullopt;
  };
  json out = {{"levels", levels},
              {"runout_m", opt_json(L[0].runout)},
              {"runout_2dx_m", opt_json(ok(1) ? L[1].runout : std::nullopt)},
              {"runout_4dx_m", opt_json(ok(2) ? L[2].runout : std::nullopt)},
              {"runout_difference_m", opt_json(ok(1) ? diff(L[0].runout, L[1].runout) : std::nullopt)},
              {"runout_difference_coarse_m", opt_json(ok(1) && ok(2) ? diff(L[1].runout, L[2].runout) : std::nullopt)},
              {"stop_time_s", opt_json(L[0].stop)},
              {"stop_time_2dx_s", opt_json(ok(1) ? L[1].stop : std::nullopt)},
              {"stop_time_difference_s", opt_json(ok(1) ? diff(L[0].stop, L[1].stop) : std::nullopt)},
              {"extra_wall_seconds", extra},
              {"extra_cost_fraction", L[0].wall > 0 ? json(extra / L[0].wall) : json(nullptr)}};
  // Observed order from the three run-outs (ratio 2) and the Richardson run-out from the two finest.
  std::string note;
  std::optional<double> p, rinf;
  if (!ok(1) || !ok(2)) {
    const std::size_t bad = !ok(1) ? 1 : 2;
    note = bad < L.size() ? "the " + std::string(bad == 1 ? "2" : "4") + " dx run " + L[bad].status +
                                (L[bad].message.empty() ? "" : ": " + L[bad].message)
                          : "cancelled before the coarse runs";
  } else {
    const OrderEstimate e = observed_order_three(4 * dx, 2 * dx, dx, *L[2].runout, *L[1].runout, *L[0].runout);
    p = e.p;
    note = e.reason;
    if (p) rinf = richardson(*L[1].runout, *L[0].runout, 2 * dx, dx, *p);
  }
  out["observed_order"] = opt_json(p);
  out["order_note"] = note;
  out["richardson_runout_m"] = opt_json(rinf);
  out["richardson_correction_m"] = opt_json(rinf ? std::optional(*rinf - *L[0].runout) : std::nullopt);
  return out;
}

}  // namespace snowsph
