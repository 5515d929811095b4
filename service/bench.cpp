// `snowsph bench`: times the force evaluation and the full predictor-corrector step of a 3-D dam break
// (the DualSPHysics CaseDambreak tank and water volume, without its obstacle) with 1 and 2 threads.
// Prints medians of repeats. A benchmark, not a test: nothing here asserts a speed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include "cli.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/run.hpp"
#include "snowsph/scene_json.hpp"
#include "snowsph/simulation.hpp"

namespace snowsph::cli {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

struct Case { SolverConfig cfg; Geometry geo; };

// Tank 1.6 x 0.67 x 0.4 m (open top), water 0.4 x 0.67 x 0.3 m against the x = 0 wall.
Case dambreak(std::size_t fluid_target, double h_factor) {
  Case c;
  const double vol = 0.4 * 0.67 * 0.3;
  c.cfg.dim = 3;
  c.cfg.dx = std::cbrt(vol / static_cast<double>(fluid_target));
  c.cfg.h_factor = h_factor;
  c.cfg.reference_depth = 0.3;
  c.cfg.art_visc.alpha = 0.1;  // CaseDambreak's value
  c.cfg.domain = {{-0.1, -0.1, -0.1}, {1.7, 0.77, 1.0}};
  c.geo.blocks.push_back({{{0, 0, 0}, {0.4, 0.67, 0.3}}, {}, true});
  Wall tank;
  tank.type = WallType::Tank;
  tank.box = {{0, 0, 0}, {1.6, 0.67, 0.4}};
  c.geo.walls.push_back(tank);
  return c;
}

// `--scene FILE --end T`: the scene's run from t = 0 to T (no outputs), with and without skipping the
// boundary particles no fluid reaches; wall time, steps and rates, medians of the repeats.
int bench_scene(const std::string& file, double end, int threads, int repeats) {
  const SceneLoad load = load_scene_file(file);
  if (!load.ok()) {
    std::fprintf(stderr, "%s: %s", file.c_str(), format_violations(load.violations).c_str());
    return 2;
  }
  std::printf("snowsph bench: %s from 0 to %.3g s, %d thread(s), median of %d run(s)\n", file.c_str(), end, threads, repeats);
  std::printf("machine: %s, %u hardware threads\n", cpu_model().c_str(), std::thread::hardware_concurrency());
  std::printf("%6s %8s %9s %8s %12s %10s %10s %14s %14s\n", "skip", "fluid", "boundary", "steps", "active_mean",
              "active_max", "wall_s", "p-steps/s", "fluid-p-st/s");
  for (bool skip : {true, false}) {
    Scene s = *load.scene;
    s.run.end_time = end;
    s.solver.skip_unreached_boundary = skip;
    std::vector<double> wall;
    RunResult r;
    for (int k = 0; k < repeats; ++k) {
      RunOptions opt;
      opt.threads = threads;
      r = run_scene(s, opt);
      wall.push_back(r.wall_seconds);
    }
    const double w = median(wall), n = static_cast<double>(r.fluid_particles + r.boundary_particles);
    const double act = r.avalanche ? r.avalanche->active_boundary_mean : 0;
    const double act_max = r.avalanche ? static_cast<double>(r.avalanche->active_boundary_max) : 0;
    std::printf("%6s %8zu %9zu %8lld %12.0f %10.0f %10.1f %14.3g %14.3g\n", skip ? "on" : "off", r.fluid_particles,
                r.boundary_particles, static_cast<long long>(r.steps), act, act_max, w, n * r.steps / w,
                static_cast<double>(r.fluid_particles) * r.steps / w);
  }
  return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& args) {
  std::size_t target = 100000;
  int repeats = 5, nsteps = 5;
  double h_factor = 1.3;
  std::string scene;
  double end = 0.5;
  int threads = 2;
  bool repeats_given = false;
  for (std::size_t k = 0; k < args.size(); ++k) {
    if (args[k] == "--scene" && k + 1 < args.size()) scene = args[++k];
    else if (args[k] == "--end" && k + 1 < args.size()) end = std::stod(args[++k]);
    else if (args[k] == "--threads" && k + 1 < args.size()) threads = int_option("--threads", args[++k], 1, 1024);
    else if (args[k] == "--particles" && k + 1 < args.size()) target = int_option("--particles", args[++k], 100, 20000000);
    else if (args[k] == "--repeats" && k + 1 < args.size()) { repeats = int_option("--repeats", args[++k], 1, 1000); repeats_given = true; }
    else if (args[k] == "--steps" && k + 1 < args.size()) nsteps = int_option("--steps", args[++k], 1, 100000);
    else if (args[k] == "--h-factor" && k + 1 < args.size()) h_factor = std::stod(args[++k]);
    else throw UsageError("unexpected argument '" + args[k] + "'");
  }
  if (!scene.empty()) return bench_scene(scene, end, threads, repeats_given ? repeats : 1);
  const Case c = dambreak(target, h_factor);
  const Particles initial = build_particles(c.cfg, c.geo);
  std::printf("snowsph bench: 3-D dam break (CaseDambreak tank, no obstacle), dx = %.5f m, h = %.3f dx\n",
              c.cfg.dx, c.cfg.h_factor);
  std::printf("machine: %s, %u hardware threads\n", cpu_model().c_str(), std::thread::hardware_concurrency());
  std::printf("%8s %10s %10s %10s %12s %12s %14s %14s\n", "threads", "fluid", "boundary", "neigh/p", "eval_ms",
              "step_ms", "p-steps/s", "fluid-p-st/s");
  for (int threads : {1, 2}) {
    Simulation sim(c.cfg, initial, threads);
    for (int w = 0; w < 2; ++w) sim.step();  // warm-up: caches, first reorder
    std::vector<double> eval, step;
    using clk = std::chrono::steady_clock;
    for (int r = 0; r < repeats; ++r) {
      auto t0 = clk::now();
      sim.compute_rates();
      eval.push_back(std::chrono::duration<double>(clk::now() - t0).count());
      t0 = clk::now();
      for (int s = 0; s < nsteps; ++s) sim.step();
      step.push_back(std::chrono::duration<double>(clk::now() - t0).count() / nsteps);
    }
    const double n = static_cast<double>(sim.particles().size()), nf = static_cast<double>(sim.fluid_count());
    const double st = median(step);
    std::printf("%8d %10.0f %10.0f %10.1f %12.2f %12.2f %14.3g %14.3g\n", threads, nf, n - nf,
                sim.mean_neighbors(), 1e3 * median(eval), 1e3 * st, n / st, nf / st);
  }
  std::printf("(medians of %d repeats of 1 evaluation and of %d steps; a step is one predictor-corrector step = 2 evaluations)\n",
              repeats, nsteps);
  return 0;
}

}  // namespace snowsph::cli
