// `snowsph bench` internals. The parent (bench.cpp) runs every case in a child process of its own
// (`snowsph bench --child KIND ...`), so each case's peak memory (VmHWM) is its own and sizes do not mask each
// other; a child prints its figures as "@key value" lines, which the parent parses into a Figures map.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace snowsph::cli::bench {

using Figures = std::map<std::string, double>;

// Children (bench_cases.cpp, bench_floor.cpp). Each prints "@key value" lines to stdout and returns 0.
int child_dambreak(const std::vector<std::string>& args);  // --particles N | --dp m, --h-factor, --obstacle, ...
int child_scene(const std::vector<std::string>& args);     // --scene FILE --steps N --threads T
int child_flow(const std::vector<std::string>& args);      // dam break from t = 0 to --end T: list reuse
int child_interleave(const std::vector<std::string>& args);  // 1 and 2 threads by turns in one process: efficiency
int child_floor(const std::vector<std::string>& args);     // STREAM triad and FMA chains, --threads T

// The operation count of one particle-step of our evaluation (bench_floor.cpp; derived there from the loops).
struct OpCount {
  // Floating-point operations (+ - * / sqrt, an FMA counts 2): the pair loops' run in float, 16 lanes wide
  // (rates_fused.cpp), the per-particle loops' in double; each is bounded by its own FMA rate.
  double flops_float = 0, flops_double = 0;
  double bytes = 0;  // bytes that must come from memory at least once (streams; neighbour data assumed cached)
  double flops() const { return flops_float + flops_double; }
};
// One step (two evaluations, integration, checks) given the directed pairs within 2h per class: fluid i with
// fluid j, fluid i with wall j, wall i with fluid j; list entries (with the skin) and particle counts.
OpCount step_ops(double pairs_ff, double pairs_fw, double pairs_wf, double list_entries, double fluid,
                 double wall);

// What the host gives this VM at the moment: the FMA chains' and a triad's rates on one thread and on two at
// once, and how long a cache line takes to pass from one thread to the other (about 55 or 250 ns, in spells
// of minutes: docs/performance-log.md, session 18). Session 19 found that the handoff does not tell how fast
// the 2-thread step is: at times one vCPU runs memory-bound loops 1.5 times slower than the other while the
// FMA chains run at full speed on both, whatever the handoff. measure() probes before and after its timed
// steps.
struct HostProbe {
  double fma_1t = 0, fma_2t = 0;      // flop/s
  double triad_1t = 0, triad_2t = 0;  // B/s
  double handoff_ns = 0;              // one-way latency of a cache line passed between the two threads
};
HostProbe probe_host();

// Helpers shared by the children.
double median(std::vector<double> v);
double vm_kib(const char* field);  // "VmRSS" or "VmHWM" from /proc/self/status, KiB; 0 when unknown
void emit(const std::string& key, double value);  // prints "@key value"

}  // namespace snowsph::cli::bench
