// The cases of `snowsph bench`, each run in a child process of its own (bench.hpp): the 3-D dam break at a
// given particle count or spacing (with or without the CaseDambreak obstacle), a scene file from t = 0 (Kato
// A), and the dam break in motion (how often the neighbour list is rebuilt once the water flows).
#include <sched.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>

#include "bench.hpp"
#include "cli.hpp"
#include "snowsph/avalanche.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/metrics.hpp"
#include "snowsph/scene_json.hpp"
#include "snowsph/simulation.hpp"
#include "snowsph/snapshot_writer.hpp"
#include "snowsph/vtk_writer.hpp"

namespace snowsph::cli::bench {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

double vm_kib(const char* field) {
  std::ifstream f("/proc/self/status");
  const std::string key = std::string(field) + ":";
  for (std::string line; std::getline(f, line);)
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(key.size()));
  return 0;
}

void emit(const std::string& key, double value) { std::printf("@%s %.9g\n", key.c_str(), value); }

namespace {

using clk = std::chrono::steady_clock;
double since(clk::time_point t0) { return std::chrono::duration<double>(clk::now() - t0).count(); }
double cpu_seconds() {  // user + system, all threads of this process
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// The DualSPHysics CaseDambreak tank (1.6 x 0.67 x 0.4 m, open top) with its water (0.4 x 0.67 x 0.3 m against
// the x = 0 wall) and, optionally, its obstacle (0.12 x 0.12 x 0.45 m at x = 0.9, y = 0.24). Spacing dx
// either given or chosen for about `fluid_target` fluid particles; alpha = 0.1 as in CaseDambreak.
Scene dambreak(double dx, std::size_t fluid_target, double h_factor, bool obstacle) {
  Scene s;
  SolverConfig& c = s.solver;
  c.dim = 3;
  c.dx = dx > 0 ? dx : std::cbrt(0.4 * 0.67 * 0.3 / static_cast<double>(fluid_target));
  c.h_factor = h_factor;
  c.reference_depth = 0.3;
  c.art_visc.alpha = 0.1;
  c.domain = {{-0.1, -0.1, -0.1}, {1.7, 0.77, 1.0}};
  s.geometry.blocks.push_back({{{0, 0, 0}, {0.4, 0.67, 0.3}}, {}, true});
  Wall tank;
  tank.type = WallType::Tank;
  tank.box = {{0, 0, 0}, {1.6, 0.67, 0.4}};
  s.geometry.walls.push_back(tank);
  if (obstacle) {
    Wall box;
    box.type = WallType::SolidBox;
    box.box = {{0.9, 0.24, 0}, {1.02, 0.36, 0.45}};
    s.geometry.walls.push_back(box);
  }
  s.run.output_interval = 0.005;  // dambreak-3d.json's, for the amortised output cost
  s.run.frame_interval = 0.02;
  return s;
}

// One list build as Simulation::update_neighbors does it (reach marks, binning, search, transpose), timed,
// then the directed pairs within 2h by class and the stored entries (with the skin).
void list_figures(const Simulation& sim, int threads) {
  const SolverConfig& cfg = sim.config();
  const Particles& P = sim.particles();
  const std::size_t n = P.size();
  NeighborhoodSearch ns(2.0 * cfg.h() * (1.0 + kNeighborSkinFraction), cfg.domain, cfg.periodic, cfg.dim);
  std::vector<std::uint8_t> passive(n), fluid(n), bin;
  for (std::size_t i = 0; i < n; ++i) fluid[i] = !(passive[i] = !P.is_fluid(i));
  NeighborList nl;
  std::vector<double> t;
  const double cpu0 = cpu_seconds();
  for (int r = 0; r < 3; ++r) {
    const auto t0 = clk::now();
    if (cfg.skip_unreached_boundary) {
      ns.update(P.x);
      ns.mark_reachable(P.x, fluid, bin);
      ns.update(P.x, &bin);
    } else {
      ns.update(P.x);
    }
    ns.find_neighbors(P.x, nl, threads, nullptr, &passive);
    t.push_back(since(t0));
  }
  double ff = 0, fw = 0, wf = 0;
  const double r2 = 4.0 * cfg.h() * cfg.h();
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const std::uint32_t j = nl.index[k];
      const Vec3 d = ns.displacement(P.x[i], P.x[j]);
      if (dot(d, d) >= r2) continue;
      (P.is_fluid(i) ? (P.is_fluid(j) ? ff : fw) : wf) += 1;
    }
  emit("build_s", median(t));
  emit("cpu_build_s", (cpu_seconds() - cpu0) / 3);
  emit("list_entries", static_cast<double>(nl.total()));
  emit("pairs_ff", ff);
  emit("pairs_fw", fw);
  emit("pairs_wf", wf);
}

// Cost of the outputs: one series row, one frame (VTK + HDF5, the second append: the first also writes the
// boundary), amortised over the steps between rows and frames at the run's mean time step.
void output_figures(const Simulation& sim, const Scene& scene, double dt) {
  const auto dir = std::filesystem::temp_directory_path() / ("snowsph-bench-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::optional<AvalancheMonitor> aval;
  if (scene.flume) aval.emplace(*scene.flume, scene.solver);
  auto t0 = clk::now();
  NamedValues row = series_row(sim, scene.metrics);
  if (aval)
    for (auto& kv : aval->sample(sim)) row.push_back(std::move(kv));
  const double row_s = since(t0);
  double frame_s = 0;
  {
    SnapshotWriter h5(dir / "snapshots.h5", "{}", scene.solver.dim, SnapshotOptions{scene.run.boundary_every_frame});
    for (int k = 0; k < 2; ++k) {
      t0 = clk::now();
      const ParticleField p = sim.pressure_field();  // as run_scene() writes them
      // (the snow only unless the scene asks for the boundary in every frame: run_scene() writes it once)
      write_vtp(dir / "frame.vtp", sim.particles(), p,
                scene.run.boundary_every_frame ? ParticleGroup::All : ParticleGroup::Fluid);
      h5.append(sim.time() + k, sim.particles(), p, sim.viscosity_field());
      frame_s = since(t0);
    }
  }
  std::filesystem::remove_all(dir);
  emit("row_s", row_s);
  emit("frame_s", frame_s);
  const double fi = scene.run.frame_interval;
  emit("output_per_step_s", dt * (row_s / scene.run.output_interval + (fi > 0 ? frame_s / fi : 0)));
}

// Steps the simulation `repeats` x `steps` times (after `warmup` steps, and on to `from` s of simulated
// time: a flow already under way), then prints the figures.
int measure(const Scene& scene, int threads, int warmup, int repeats, int steps, double from = 0) {
  const double rss0 = vm_kib("VmRSS");
  Simulation sim(scene.solver, build_particles(scene.solver, scene.geometry), threads);
  for (int w = 0; w < warmup; ++w)
    if (!sim.step()) break;
  while (sim.time() < from && !sim.diagnostic()) sim.step();
  sim.reset_phase_times();
  const auto builds0 = sim.neighbor_list_builds();
  const auto steps0 = sim.steps();
  const double t_start = sim.time();
  const Simulation::SolveStats vs0 = sim.viscous_solve_stats();
  std::vector<double> per_step;
  double active = 0;
  const HostProbe before = probe_host();
  const double cpu0 = cpu_seconds();
  for (int r = 0; r < repeats && !sim.diagnostic(); ++r) {
    const auto t0 = clk::now();
    int done = 0;
    for (; done < steps && sim.step(); ++done) active += static_cast<double>(sim.active_boundary());
    if (done > 0) per_step.push_back(since(t0) / done);
  }
  const double cpu = cpu_seconds() - cpu0;
  const HostProbe after = probe_host();
  const double hwm = vm_kib("VmHWM");
  if (sim.diagnostic()) std::fprintf(stderr, "unstable: %s\n", sim.diagnostic()->message().c_str());
  const double ns = static_cast<double>(sim.steps() - steps0);
  const double n = static_cast<double>(sim.particles().size()), nf = static_cast<double>(sim.fluid_count());
  emit("particles", n);
  emit("fluid", nf);
  emit("active_boundary", ns > 0 ? active / ns : 0);
  emit("mean_neighbors", sim.mean_neighbors());
  emit("steps", ns);
  emit("step_s", median(per_step));
  emit("cpu_step_s", cpu / std::max(1.0, static_cast<double>(sim.steps() - steps0)));
  emit("sim_time_s", sim.time());
  const double dt = ns > 0 ? (sim.time() - t_start) / ns : 0;
  emit("dt_s", dt);
  const auto& ph = sim.phase_times();
  const double d = ns > 0 ? ns : 1;
  emit("ph_neighbors", ph.neighbors / d);
  emit("ph_density", ph.density / d);
  emit("ph_forces", ph.forces / d);
  emit("ph_viscous", ph.viscous / d);
  emit("ph_integration", (ph.step - ph.neighbors - ph.density - ph.forces - ph.viscous) / d);
  emit("ph_step", ph.step / d);
  emit("builds", static_cast<double>(sim.neighbor_list_builds() - builds0));
  // The host's 2-thread speed-up on the FMA chains, before and after the timed steps (ideal 2).
  emit("host_speedup_before", before.fma_2t / before.fma_1t);
  emit("host_speedup_after", after.fma_2t / after.fma_1t);
  emit("host_fma_1t_flops", 0.5 * (before.fma_1t + after.fma_1t));
  emit("host_triad_speedup_before", before.triad_2t / before.triad_1t);
  emit("host_triad_speedup_after", after.triad_2t / after.triad_1t);
  emit("host_triad_1t_Bps", 0.5 * (before.triad_1t + after.triad_1t));
  emit("host_handoff_ns_before", before.handoff_ns);
  emit("host_handoff_ns_after", after.handoff_ns);
  const auto& vs = sim.viscous_solve_stats();
  if (vs.solves > vs0.solves)
    emit("cg_per_solve", static_cast<double>(vs.iterations - vs0.iterations) / static_cast<double>(vs.solves - vs0.solves));
  emit("rss0_kib", rss0);
  emit("hwm_kib", hwm);
  emit("bytes_per_particle", (hwm - rss0) * 1024.0 / n);
  // The outputs before the list figures, whose own list would hide their peak: the peak with two frames
  // written (VTK and HDF5) is what a run of the scene needs, less its stability monitor (8 B per particle).
  output_figures(sim, scene, dt);
  emit("bytes_per_particle_output", (vm_kib("VmHWM") - rss0) * 1024.0 / n);
  list_figures(sim, threads);
  return sim.diagnostic() ? 1 : 0;
}

struct Options {
  double dx = 0, h_factor = 1.3, end = 0.5, from = 0;
  std::size_t particles = 100000;
  bool obstacle = false;
  NeighborStorage neighbors = NeighborStorage::VerletList;
  int threads = 1, steps = 5, repeats = 5, warmup = 2, rounds = 10;
  std::string scene;
};

Options parse(const std::vector<std::string>& args) {
  Options o;
  for (std::size_t k = 0; k + 1 < args.size(); k += 2) {
    const std::string& a = args[k];
    const std::string& v = args[k + 1];
    if (a == "--dp") o.dx = std::stod(v);
    else if (a == "--h-factor") o.h_factor = std::stod(v);
    else if (a == "--end") o.end = std::stod(v);
    else if (a == "--from") o.from = std::stod(v);
    else if (a == "--particles") o.particles = static_cast<std::size_t>(int_option(a, v, 100, 20000000));
    else if (a == "--obstacle") o.obstacle = v == "1";
    else if (a == "--neighbors") {
      if (v != "verlet_list" && v != "cell_scan") throw UsageError("bench child: --neighbors is verlet_list or cell_scan");
      o.neighbors = v == "cell_scan" ? NeighborStorage::CellScan : NeighborStorage::VerletList;
    }
    else if (a == "--threads") o.threads = int_option(a, v, 1, 1024);
    else if (a == "--steps") o.steps = int_option(a, v, 1, 1000000);
    else if (a == "--repeats") o.repeats = int_option(a, v, 1, 1000);
    else if (a == "--warmup") o.warmup = int_option(a, v, 0, 1000000);
    else if (a == "--scene") o.scene = v;
    else if (a == "--rounds") o.rounds = int_option(a, v, 1, 100000);
    else throw UsageError("bench child: unexpected argument '" + a + "'");
  }
  return o;
}

}  // namespace

int child_dambreak(const std::vector<std::string>& args) {
  const Options o = parse(args);
  Scene s = dambreak(o.dx, o.particles, o.h_factor, o.obstacle);
  s.solver.neighbors = o.neighbors;
  emit("dx", s.solver.dx);
  return measure(s, o.threads, o.warmup, o.repeats, o.steps);
}

int child_scene(const std::vector<std::string>& args) {
  const Options o = parse(args);
  const SceneLoad load = load_scene_file(o.scene);
  if (!load.ok()) {
    std::fprintf(stderr, "%s: %s", o.scene.c_str(), format_violations(load.violations).c_str());
    return 2;
  }
  emit("dx", load.scene->solver.dx);
  emit("end_time_s", load.scene->run.end_time);
  emit("from_s", o.from);
  return measure(*load.scene, o.threads, 0, 1, o.steps, o.from);  // one trajectory, timed from t = --from
}

// Parallel efficiency with both thread counts under the same host state. The efficiency t1 / (2 t2) from two
// children is only as good as the host's steadiness between them (session 21's bench read 81-121 %), and on
// this VM t1 also depends on which vCPU the thread runs on: at times one runs memory-bound loops about 1.5
// times slower (session 19). So one process holds two simulations of the same scene, on 1 and on 2 threads,
// and steps them by turns, --steps timed steps each after one untimed, --rounds times; the 1-thread one is
// pinned to each allowed CPU in turn (the 2-thread one runs on all). The results do not depend on the thread
// count (docs/validation.md), so the two do the same work step for step. The efficiency is stated against the
// faster CPU's single thread (the strict reading) and against the slower's. Case: the dam break's options,
// or --scene FILE (optionally --from T: both first run on to T s, untimed).
int child_interleave(const std::vector<std::string>& args) {
  const Options o = parse(args);
  Scene s;
  if (!o.scene.empty()) {
    const SceneLoad load = load_scene_file(o.scene);
    if (!load.ok()) {
      std::fprintf(stderr, "%s: %s", o.scene.c_str(), format_violations(load.violations).c_str());
      return 2;
    }
    s = *load.scene;
  } else {
    s = dambreak(o.dx, o.particles, o.h_factor, o.obstacle);
    s.solver.neighbors = o.neighbors;
  }
  // The 2-thread one first: its team's second thread inherits the affinity the process has now (all CPUs),
  // not the single CPU the 1-thread runs are pinned to below.
  Simulation two(s.solver, build_particles(s.solver, s.geometry), 2);
  Simulation one(s.solver, build_particles(s.solver, s.geometry), 1);
  cpu_set_t all;
  CPU_ZERO(&all);
  sched_getaffinity(0, sizeof all, &all);
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &all)) cpus.push_back(c);
  const auto pin = [&](int c) {
    cpu_set_t one_cpu;
    CPU_ZERO(&one_cpu);
    CPU_SET(c, &one_cpu);
    sched_setaffinity(0, sizeof one_cpu, &one_cpu);
  };
  for (Simulation* sim : {&one, &two}) {
    for (int w = 0; w < o.warmup && sim->step(); ++w) {}
    while (sim->time() < o.from && !sim->diagnostic()) sim->step();
  }
  std::vector<std::vector<double>> t1(cpus.size());
  std::vector<double> t2;
  // Each phase's seconds (Simulation::phase_times(): list, density, forces, viscous solve, the rest), summed
  // over the timed steps of each simulation (the 1-thread one's over both CPUs' turns).
  using Phases = std::array<double, 5>;
  Phases ph1{}, ph2{};
  int n1 = 0, n2 = 0;
  const auto add_phases = [](const Simulation& sim, Phases& to) {
    const auto& p = sim.phase_times();
    const double rest = p.step - p.neighbors - p.density - p.forces - p.viscous;
    const double v[5] = {p.neighbors, p.density, p.forces, p.viscous, rest};
    for (int k = 0; k < 5; ++k) to[static_cast<std::size_t>(k)] += v[k];
  };
  // Each turn starts with one untimed step: the first step after the other simulation's turn finds its
  // arrays out of cache (the paper case's equation of state read 0.94 ms per 2-thread step with 10 timed
  // steps per turn and 0.30 with 50, docs/performance-log.md, session 23), and a run does not switch.
  const auto timed = [&](Simulation& sim, Phases& phases, int& counted) {
    if (!sim.step()) return 0.0;
    sim.reset_phase_times();
    const auto t0 = clk::now();
    int done = 0;
    while (done < o.steps && sim.step()) ++done;
    if (done != o.steps) return 0.0;
    add_phases(sim, phases);
    counted += done;
    return since(t0) / done;
  };
  for (int r = 0; r < o.rounds && !one.diagnostic() && !two.diagnostic(); ++r) {
    // (the order alternates, so neither always runs first after the other has filled the caches)
    const std::size_t c = static_cast<std::size_t>(r / 2) % cpus.size();
    const auto run_one = [&] {
      pin(cpus[c]);
      const double t = timed(one, ph1, n1);
      sched_setaffinity(0, sizeof all, &all);
      return t;
    };
    double s1, s2;
    if (r % 2 == 0) { s1 = run_one(); s2 = timed(two, ph2, n2); }
    else { s2 = timed(two, ph2, n2); s1 = run_one(); }
    if (s1 > 0) t1[c].push_back(s1);
    if (s2 > 0) t2.push_back(s2);
  }
  // Same work only if the same state: the positions must agree to the bit (test bench.interleave_lockstep).
  const auto& x1 = one.particles().x;
  const auto& x2 = two.particles().x;
  bool parted = one.steps() != two.steps() || one.time() != two.time() || x1.size() != x2.size();
  for (std::size_t i = 0; !parted && i < x1.size(); ++i)
    parted = std::memcmp(&x1[i], &x2[i], sizeof x1[i]) != 0;
  if (parted)
    std::fprintf(stderr, "interleave: the 1- and 2-thread simulations parted (%lld / %lld steps, t = %.9g / %.9g s)\n",
                 static_cast<long long>(one.steps()), static_cast<long long>(two.steps()), one.time(), two.time());
  emit("particles", static_cast<double>(one.particles().size()));
  emit("fluid", static_cast<double>(one.fluid_count()));
  emit("rounds", static_cast<double>(t2.size()));
  double fast = 0, slow = 0, rate = 0;  // rate: the CPUs' steps per second added up
  for (std::size_t c = 0; c < cpus.size(); ++c) {
    const double m = median(t1[c]);
    emit("step_1t_cpu" + std::to_string(cpus[c]) + "_s", m);
    if (m > 0) { fast = fast > 0 ? std::min(fast, m) : m; slow = std::max(slow, m); }
    if (c < 2 && m > 0) rate += 1 / m;
  }
  const double m2 = median(t2);
  emit("step_2t_s", m2);
  emit("eff_vs_fast", m2 > 0 ? fast / (2 * m2) : 0);
  emit("eff_vs_slow", m2 > 0 ? slow / (2 * m2) : 0);
  // Against what the two CPUs could do together at their own speeds (equal to eff_vs_fast when they are equal):
  // the share of the machine's throughput the 2-thread step gets.
  emit("eff_vs_both", m2 > 0 && rate > 0 ? 1 / (rate * m2) : 0);
  // Phase by phase, where the 2-thread step loses: t1 / (2 t2) of each phase's mean over the timed steps.
  // The two simulations time the same steps (lockstep), so both sums hold the same work, the rare list
  // builds of a case from rest included. (Until session 23 each CPU's turns were rated apart: a build falling
  // in one CPU's turns only made the list look almost free on the other, 17 % on the dam break.)
  const char* names[5] = {"neighbors", "density", "forces", "viscous", "rest"};
  for (std::size_t k = 0; k < 5; ++k) {
    const double p1 = n1 > 0 ? ph1[k] / n1 : 0, p2 = n2 > 0 ? ph2[k] / n2 : 0;
    emit(std::string("ph2_") + names[k] + "_s", p2);
    emit(std::string("eff_phase_") + names[k], p2 > 0 ? p1 / (2 * p2) : 0);
  }
  emit("sim_time_s", one.time());
  emit("parted", parted ? 1 : 0);
  return one.diagnostic() || two.diagnostic() ? 1 : parted ? 3 : 0;
}

// The dam break flowing from t = 0 to --end: list builds per step once the water moves (the skin's rule makes
// this independent of the resolution: skin and time step both scale with h), and the phase split.
int child_flow(const std::vector<std::string>& args) {
  const Options o = parse(args);
  Scene s = dambreak(o.dx, o.particles, o.h_factor, o.obstacle);
  s.solver.neighbors = o.neighbors;
  Simulation sim(s.solver, build_particles(s.solver, s.geometry), o.threads);
  sim.reset_phase_times();
  const auto b0 = sim.neighbor_list_builds();
  const auto t0 = clk::now();
  while (sim.time() < o.end && sim.step()) {}
  const double wall = since(t0), ns = static_cast<double>(sim.steps());
  emit("particles", static_cast<double>(sim.particles().size()));
  emit("fluid", static_cast<double>(sim.fluid_count()));
  emit("steps", ns);
  emit("sim_time_s", sim.time());
  emit("builds", static_cast<double>(sim.neighbor_list_builds() - b0));
  emit("step_s", wall / ns);
  const auto& ph = sim.phase_times();
  emit("ph_neighbors", ph.neighbors / ns);
  emit("ph_density", ph.density / ns);
  emit("ph_forces", ph.forces / ns);
  emit("ph_integration", (ph.step - ph.neighbors - ph.density - ph.forces - ph.viscous) / ns);
  emit("mean_neighbors", sim.mean_neighbors());
  return sim.diagnostic() ? 1 : 0;
}

}  // namespace snowsph::cli::bench
