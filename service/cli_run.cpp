// `snowsph run`, `snowsph check`, `snowsph params`.
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>

#include "cli.hpp"
#include "snowsph/error_estimate.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/params.hpp"
#include "snowsph/run.hpp"
#include "snowsph/scene_json.hpp"
#include "snowsph/summary_json.hpp"

namespace snowsph::cli {

int int_option(const std::string& name, const std::string& value, int min, int max) {
  try {
    std::size_t used = 0;
    const int v = std::stoi(value, &used);
    if (used == value.size() && v >= min && v <= max) return v;
  } catch (const std::exception&) {
  }
  throw UsageError(name + " must be an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
                   "], got '" + value + "'");
}

double number_option(const std::string& name, const std::string& value, double min, double max) {
  try {
    std::size_t used = 0;
    const double v = std::stod(value, &used);
    if (used == value.size() && std::isfinite(v) && v >= min && v <= max) return v;
  } catch (const std::exception&) {
  }
  std::ostringstream m;
  m << name << " must be a number in [" << min << ", " << max << "], got '" << value << "'";
  throw UsageError(m.str());
}

void make_out_dir(const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out))
    throw UsageError("--out " + out + ": cannot make it a directory" + (ec ? " (" + ec.message() + ")" : " (a file is in the way)"));
}

namespace {

// Ctrl-C stops a run at the next step as `cancelled`, with its outputs so far written (the process's only
// global; the solver itself has none).
std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted.store(true); }

std::optional<SceneLoad> load_or_report(const std::string& path) {
  SceneLoad load = load_scene_file(path);
  if (!load.ok()) {
    std::cerr << path << ": " << load.violations.size() << " problem(s):\n" << format_violations(load.violations);
    return std::nullopt;
  }
  for (const auto& w : load.warnings) std::cerr << path << ": warning: " << w << "\n";
  return load;
}

// A scene this machine cannot hold is refused before any particle is made (exit 2), as the service refuses one
// over its particle cap: without this, dx = 1e-6 m on the dam break set out to make 6.5e9 particles. The bound
// is the least memory per particle measured at 10^6 particles (docs/performance.md: 600 B with the Verlet
// list, 293 B with cell_scan), so a scene refused here could not have run; one accepted may still not fit.
bool refused_for_memory(const Scene& s, const std::string& path) {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return false;
  const double memory_B = static_cast<double>(pages) * static_cast<double>(page);
  const double per_particle_B = s.solver.neighbors == NeighborStorage::CellScan ? 290.0 : 600.0;
  const auto cap = static_cast<std::size_t>(memory_B / per_particle_B);
  const ParticleCounts n = count_particles(s.solver, s.geometry, cap);
  if (!n.over_limit) return false;
  std::ostringstream m;
  m << "the scene would make more than " << cap << " particles (at least " << n.fluid << " fluid + " << n.boundary
    << " boundary): at " << per_particle_B << " B each, the least measured, more than this machine's "
    << memory_B / (1024.0 * 1024.0 * 1024.0) << " GiB of memory; use a larger dx";
  std::ostringstream dx;
  dx << s.solver.dx;
  std::cerr << path << ": 1 problem(s):\n" << format_violations({Violation{"/resolution/dx", dx.str(), m.str()}});
  return true;
}

std::string hms(double s) {
  char b[32];
  const long t = static_cast<long>(s + 0.5);
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

// A progress bar on a terminal; plain lines (every 5 s) when the output is a file or pipe.
std::function<void(const Progress&)> progress_printer() {
  const bool tty = isatty(STDERR_FILENO);
  auto last_line = std::make_shared<double>(-1e9);
  return [tty, last_line](const Progress& p) {
    const double frac = p.end_time > 0 ? std::min(1.0, p.time / p.end_time) : 1.0;
    char line[200];
    std::snprintf(line, sizeof line, "t = %.4f / %.4g s  %5.1f%%  %lld steps  %.0f steps/s  %.3g particle-steps/s  ETA %s",
                  p.time, p.end_time, 100 * frac, static_cast<long long>(p.steps),
                  p.wall_seconds > 0 ? p.steps / p.wall_seconds : 0.0, p.particle_steps_per_second,
                  hms(p.eta_seconds).c_str());
    if (tty) {
      const int width = 24, filled = static_cast<int>(frac * width);
      std::fprintf(stderr, "\r[%s%s] %s\033[K", std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), line);
      if (frac >= 1.0) std::fprintf(stderr, "\n");
    } else if (p.wall_seconds - *last_line >= 5.0 || frac >= 1.0) {
      *last_line = p.wall_seconds;
      std::fprintf(stderr, "%s\n", line);
    }
  };
}

}  // namespace

int cmd_run(const std::vector<std::string>& args) {
  std::string scene_path, out;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool frames = true;
  for (std::size_t k = 0; k < args.size(); ++k) {
    if (args[k] == "--out" && k + 1 < args.size()) {
      if (!out.empty()) throw UsageError("--out given twice");
      out = args[++k];
    } else if (args[k] == "--threads" && k + 1 < args.size()) threads = int_option("--threads", args[++k], 1, 1024);
    else if (args[k] == "--no-frames") frames = false;
    else if (!args[k].empty() && args[k][0] != '-' && scene_path.empty()) scene_path = args[k];
    else throw UsageError("unexpected argument '" + args[k] + "'");
  }
  if (scene_path.empty()) throw UsageError("run needs a scene file");
  if (out.empty()) throw UsageError("run needs --out DIR");
  const auto load = load_or_report(scene_path);
  if (!load || refused_for_memory(*load->scene, scene_path)) return 2;
  make_out_dir(out);
  const Scene* scene = &*load->scene;
  RunOptions opt;
  opt.scene_json = load->normalised.dump();
  opt.out_dir = out;
  opt.threads = threads;
  opt.write_frames = frames;
  opt.on_progress = progress_printer();
  opt.cancel = &g_interrupted;
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const RunResult res = run_scene(*scene, opt);
  nlohmann::json summary = run_summary(*scene, res, threads);
  if (scene->run.error_estimate && res.status == RunStatus::Completed) {
    std::cerr << "snowsph: error estimate: the same snow at about 2 dx and 4 dx\n";
    summary["error_estimate"] = run_error_estimate(load->normalised, *scene, res, opt);
  }
  // (the handlers stay until summary.json is written: a second Ctrl-C must not lose it)
  write_json_file(std::filesystem::path(out) / "summary.json", summary);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::cout << "snowsph: " << to_string(res.status) << " - " << res.steps << " steps to t = " << res.sim_time
            << " s in " << res.wall_seconds << " s wall (" << res.fluid_particles << " fluid + "
            << res.boundary_particles << " boundary particles, " << threads << " threads)\n";
  if (res.diagnostic) std::cout << "snowsph: " << res.diagnostic->message() << "\n";
  if (!res.limit_message.empty()) std::cout << "snowsph: " << res.limit_message << "\n";
  for (const auto& w : res.warnings)  // the stability monitor's (summary.json "warnings" has them all)
    std::cout << "snowsph: warning: " << w.message << " (" << w.samples << " samples)\n";
  if (summary.contains("error_estimate")) {
    const auto& e = summary["error_estimate"];
    auto v = [&](const char* k, const char* unit) {
      return e[k].is_number() ? std::to_string(e[k].get<double>()) + unit : std::string("n/a");
    };
    // The coarse levels' own spacings (about 2 dx and 4 dx: error_estimate.hpp).
    auto at = [&](std::size_t k) {
      const auto& l = e["levels"];
      return k < l.size() ? " (dx " + std::to_string(l[k]["dx_m"].get<double>()) + " m)" : std::string();
    };
    std::cout << "snowsph: error estimate: run-out " << v("runout_m", " m") << ", at 2 dx" << at(1) << " "
              << v("runout_2dx_m", " m") << ", at 4 dx" << at(2) << " " << v("runout_4dx_m", " m")
              << "; observed order " << v("observed_order", "")
              << ", Richardson run-out " << v("richardson_runout_m", " m")
              << (e["order_note"].get<std::string>().empty() ? "" : " (" + e["order_note"].get<std::string>() + ")")
              << "; " << v("extra_wall_seconds", " s") << " extra wall\n";
  }
  std::cout << "snowsph: wrote " << out << "/summary.json, " << out << "/series.csv";
  if (!res.frames.empty()) std::cout << ", " << out << "/frames.pvd (" << res.frames.size() << " frames; open in ParaView)";
  std::cout << "\n";
  return res.status == RunStatus::Completed ? 0 : 1;
}

int cmd_check(const std::vector<std::string>& args) {
  if (args.size() != 1) throw UsageError("check takes one scene file");
  const auto load = load_or_report(args[0]);
  if (!load) return 2;
  std::cout << describe_scene(*load->scene) << "\n";
  return 0;
}

int cmd_params(const std::vector<std::string>& args) {
  if (args.size() > 1 || (!args.empty() && args[0] != "--markdown")) throw UsageError("params takes only --markdown");
  std::cout << params_markdown();
  return 0;
}

}  // namespace snowsph::cli
