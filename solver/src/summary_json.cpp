#include "snowsph/summary_json.hpp"

#include <fstream>
#include <stdexcept>

namespace snowsph {

nlohmann::json run_summary(const Scene& scene, const RunResult& r, int threads) {
  using nlohmann::json;
  const auto& c = scene.solver;
  json metrics = json::object();
  for (const auto& [k, v] : r.final_metrics) metrics[k] = v;
  json diag = nullptr;
  if (r.diagnostic)
    diag = {{"step", r.diagnostic->step}, {"time_s", r.diagnostic->time}, {"particle", r.diagnostic->particle},
            {"quantity", r.diagnostic->quantity}, {"value", r.diagnostic->value}, {"limit", r.diagnostic->limit},
            {"message", r.diagnostic->message()}};
  else if (!r.limit_message.empty())
    diag = {{"message", r.limit_message}};
  const double mean_dt = r.steps > 0 ? r.dt.sum / static_cast<double>(r.steps) : 0.0;
  const double fluid_rate = r.wall_seconds > 0 ? r.fluid_particles * static_cast<double>(r.steps) / r.wall_seconds : 0;
  return {
      {"scene", scene.name},
      {"dimension", c.dim},
      {"status", to_string(r.status)},
      {"diagnostic", diag},
      {"particles", {{"fluid", r.fluid_particles}, {"boundary", r.boundary_particles}}},
      {"steps", r.steps},
      {"simulated_time_s", r.sim_time},
      {"end_time_s", scene.run.end_time},
      {"wall_seconds", r.wall_seconds},
      {"threads", threads},
      {"particle_steps_per_second", r.particle_steps_per_second},
      {"fluid_particle_steps_per_second", fluid_rate},
      {"mean_neighbors_per_fluid_particle", r.mean_neighbors},
      {"time_step", {{"min_s", r.steps ? r.dt.min : 0.0}, {"max_s", r.dt.max}, {"mean_s", mean_dt},
                     {"governed_by", {{"courant", r.dt.governed[0]}, {"force", r.dt.governed[1]},
                                      {"viscous", r.dt.governed[2]}}}}},
      {"mass", {{"initial_kg", r.initial_mass}, {"final_kg", r.final_mass}}},
      {"solver", {{"integrator", "predictor_corrector"}, {"kernel", "cubic_spline"}, {"dx_m", c.dx},
                  {"h_m", c.h()}, {"c0_m_s", c.c0()}, {"material", to_string(c.material.model)},
                  {"viscosity_Pa_s", c.material.viscosity}, {"boundary", "dynamic"},
                  {"viscosity_treatment", !c.material.viscous() ? "none"
                                          : c.material.treatment == ViscosityTreatment::Implicit ? "implicit"
                                          : c.material.model == MaterialModel::BinghamMohrCoulomb ? "explicit_cap"
                                                                                                  : "explicit"},
                  {"viscosity_cap_Pa_s", c.material.model == MaterialModel::BinghamMohrCoulomb &&
                                                 c.material.treatment == ViscosityTreatment::Explicit
                                             ? json(c.viscosity_cap()) : json(nullptr)},
                  {"viscous_solve", r.viscous.solves == 0 ? json(nullptr)
                                    : json{{"solves", r.viscous.solves},
                                           {"picard_passes_mean", r.viscous.steps ? static_cast<double>(r.viscous.picard_passes) / r.viscous.steps : 0.0},
                                           {"picard_passes_max", r.viscous.max_picard_passes},
                                           {"preconditioner", c.material.solver_sgs ? "symmetric_gauss_seidel" : "jacobi"},
                                           {"cg_iterations_mean", static_cast<double>(r.viscous.iterations) / r.viscous.solves},
                                           {"cg_iterations_max", r.viscous.max_iterations},
                                           {"final_residual", r.viscous.last_residual},
                                           {"max_residual", r.viscous.max_residual},
                                           {"seconds", r.viscous.seconds},
                                           {"share_of_wall_time", r.wall_seconds > 0 ? r.viscous.seconds / r.wall_seconds : 0.0}}},
                  {"viscosity_cap_hit_fraction", r.viscosity_evaluations > 0
                                                     ? json(static_cast<double>(r.viscosity_cap_hits) / r.viscosity_evaluations)
                                                     : json(nullptr)}}},
      {"metrics", metrics},
  };
}

void write_json_file(const std::filesystem::path& file, const nlohmann::json& j) {
  const auto tmp = std::filesystem::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << j.dump(2) << "\n";
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
  }
  std::filesystem::rename(tmp, file);
}

}  // namespace snowsph
