// The floor of `snowsph bench`: what this machine can do at best (a STREAM triad for memory bandwidth, chains
// of independent FMAs for the flop rates in double and in float, 1 and 2 threads) and how much work one
// particle-step of our force evaluation is (flops and bytes, counted from the loops of solver/src/). The
// lower bound on the time of a particle-step is max(pair flops / float rate + particle flops / double rate,
// bytes / bandwidth); docs/performance.md, *The floor*, explains the count.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include "bench.hpp"
#include "cli.hpp"
#include "snowsph/partner_loads.hpp"
#include "snowsph/vec.hpp"

namespace snowsph::cli::bench {

OpCount step_ops(double pairs_ff, double pairs_fw, double pairs_wf, double list_entries, double fluid,
                 double wall) {
  // Flops per directed pair within 2h and evaluation, inviscid water without density diffusion (the dam
  // break's configuration), an FMA counted as 2, sqrt and division as 1 each. One walk of the list per
  // evaluation (solver/src/rates_fused.cpp), in float:
  //  fluid i: d = xi - xj 3, r2 5, sqrt 1, F(r) 6 (R = r/h 1; 7/8 of the pairs lie in the outer shell
  //    1 <= R < 2 with 5 more, 1/8 inside with 3 more), grad W = F d 3, vij 3, drho += m vij.gradW 7, pair
  //    mean density 2, v.r 5, the viscosity term for approaching pairs 8 (half the pairs: 4),
  //    a -= m (Pi/rho2 + Pj/rho2 + Pi_ij) grad W 9 = 48;
  //  wall i (continuity only): d, r2, sqrt, F, grad W 18, vij 3, drho 7 = 28.
  constexpr double kFluidPair = 48, kWallPair = 28;
  // Per particle and step, in double: fluid 86 (equation of state 9 per evaluation, the pass's epilogue 5,
  // the time step's norms 12, predictor 14, corrector 28, check 1, list-age check 8); wall 28 (EOS, epilogue,
  // density).
  constexpr double kFluid = 86, kWall = 28;
  OpCount c;
  c.flops_float = 2 * kFluidPair * (pairs_ff + pairs_fw) + 2 * kWallPair * pairs_wf;
  c.flops_double = kFluid * fluid + kWall * wall;
  // Bytes streamed per step, counting each array a loop touches once per loop (a neighbour's data is reused
  // from cache: particles are stored in cell order; so is a particle's own record, which its partners read
  // too) and writes once (no write-allocate), a loop's index array included:
  //  the list: 4 B per entry (with the skin) and 4 B offset, read once per evaluation (2 reads a step);
  //    list_entries is the total, split here in proportion to the entries that are fluid-owned
  //    (pairs_ff + pairs_fw);
  //  per fluid particle 964 B:
  //    per evaluation (x 2): the equation of state and the records (rates.cpp) 134 (index 4, rho 8, kind 1,
  //      x 24, v 24, m 8, passive 1, the 64-B record written); the pass 89 (record 64, offset 4, passive 1,
  //      drho 8 and the 12-B float acceleration written);
  //    per step: the time step 40 (index 4, v 24, acceleration 12), predictor 196 (rho, rho0 and drho 36 with
  //      the index; index 4, x and v read and written 96, x0 and v0 written 48, acceleration 12), corrector
  //      141 (29; 112), state check 61 (index 4, rho 8, kind 1, x 24, v 24), the list-age check twice 2 x 40
  //      (index 4, x 24, the float x at the build 12);
  //  per active wall particle 556 B: per evaluation the EOS 150 (index 4, rho 8, kind 1, passive 1, m 8, the
  //    record's line read and written 128: four of its fields change) and the pass 89 (as fluid); per step
  //    predictor 36, corrector 29, check 13.
  //  (Sessions 3-18 counted 826 and 430 B, from the loops as they were before the float records.)
  c.bytes = 2 * 4 * (list_entries + fluid + wall) + 964 * fluid + 556 * wall;
  return c;
}

namespace {

using clk = std::chrono::steady_clock;
constexpr int kChains = 16;  // independent FMA chains: more than latency (4) x units (2) on current x86

// Flops per second of kChains independent chains acc = acc * a + b, vector width of the build (AVX-512 here).
double fma_vector_rate(long iters) {
  const auto t0 = clk::now();
  double sum = 0;
#if defined(__AVX512F__)
  __m512d acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm512_set1_pd(1.0 + 1e-3 * c);
  const __m512d a = _mm512_set1_pd(0.999999999), b = _mm512_set1_pd(1e-9);
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm512_fmadd_pd(acc[c], a, b);
  alignas(64) double out[8];
  for (int c = 0; c < kChains; ++c) {
    _mm512_store_pd(out, acc[c]);
    for (double x : out) sum += x;
  }
  constexpr int lanes = 8;
#elif defined(__AVX2__) && defined(__FMA__)
  __m256d acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_pd(1.0 + 1e-3 * c);
  const __m256d a = _mm256_set1_pd(0.999999999), b = _mm256_set1_pd(1e-9);
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_pd(acc[c], a, b);
  alignas(32) double out[4];
  for (int c = 0; c < kChains; ++c) { _mm256_store_pd(out, acc[c]); sum += out[0] + out[1] + out[2] + out[3]; }
  constexpr int lanes = 4;
#else
  double acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = 1.0 + 1e-3 * c;
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = std::fma(acc[c], 0.999999999, 1e-9);
  for (int c = 0; c < kChains; ++c) sum += acc[c];
  constexpr int lanes = 1;
#endif
  const double s = std::chrono::duration<double>(clk::now() - t0).count();
  if (sum == 42.0) std::puts("");  // keeps the chains alive
  return 2.0 * lanes * kChains * static_cast<double>(iters) / s;
}

// The same chains in float: what the pair loops, which run 16 floats wide, can reach (twice the double rate
// on AVX-512).
double fma_float_rate(long iters) {
  const auto t0 = clk::now();
  double sum = 0;
#if defined(__AVX512F__)
  __m512 acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm512_set1_ps(1.0f + 1e-3f * static_cast<float>(c));
  const __m512 a = _mm512_set1_ps(0.9999999f), b = _mm512_set1_ps(1e-7f);
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm512_fmadd_ps(acc[c], a, b);
  alignas(64) float out[16];
  for (int c = 0; c < kChains; ++c) {
    _mm512_store_ps(out, acc[c]);
    for (float x : out) sum += x;
  }
  constexpr int lanes = 16;
#elif defined(__AVX2__) && defined(__FMA__)
  __m256 acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_ps(1.0f + 1e-3f * static_cast<float>(c));
  const __m256 a = _mm256_set1_ps(0.9999999f), b = _mm256_set1_ps(1e-7f);
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_ps(acc[c], a, b);
  alignas(32) float out[8];
  for (int c = 0; c < kChains; ++c) {
    _mm256_store_ps(out, acc[c]);
    for (float x : out) sum += x;
  }
  constexpr int lanes = 8;
#else
  float acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = 1.0f + 1e-3f * static_cast<float>(c);
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = std::fma(acc[c], 0.9999999f, 1e-7f);
  for (int c = 0; c < kChains; ++c) sum += acc[c];
  constexpr int lanes = 1;
#endif
  const double s = std::chrono::duration<double>(clk::now() - t0).count();
  if (sum == 42.0) std::puts("");  // keeps the chains alive
  return 2.0 * lanes * kChains * static_cast<double>(iters) / s;
}

// The same chains one double at a time (what the solver's pair loops, which are not vectorised, can reach).
__attribute__((optimize("no-tree-vectorize"))) double fma_scalar_rate(long iters) {
  const auto t0 = clk::now();
  double acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = 1.0 + 1e-3 * c;
  for (long k = 0; k < iters; ++k)
    for (int c = 0; c < kChains; ++c) acc[c] = std::fma(acc[c], 0.999999999, 1e-9);
  double sum = 0;
  for (int c = 0; c < kChains; ++c) sum += acc[c];
  const double s = std::chrono::duration<double>(clk::now() - t0).count();
  if (sum == 42.0) std::puts("");
  return 2.0 * kChains * static_cast<double>(iters) / s;
}

// Runs f on every thread at once and returns the sum of their rates; best of `reps`.
template <class F>
double all_threads(int threads, int reps, F f) {
  double best = 0;
  for (int r = 0; r < reps; ++r) {
    double total = 0;
#pragma omp parallel num_threads(threads) reduction(+ : total)
    total += f();
    best = std::max(best, total);
  }
  return best;
}

// What reading a partner's fields through a neighbour list costs, in ns per list entry on one thread: the 16
// float fields the rate pass reads, gathered field by field, against snowsph/partner_loads.hpp's record copy
// (then a loop over consecutive memory); a 3-vector product c_k x_j by gathers, against the padded one. The
// list is synthetic but shaped like the solver's on cell-sorted particles: 30,000 particles, 81 partners
// each, in 9 runs of 9 consecutive indices within 400 of the row's own. Best of 7 walks of the whole list.
void partner_load_rates() {
  constexpr std::uint32_t kN = 30000, kRuns = 9, kRun = 9;
  constexpr std::size_t kF = detail::kRecord;
  std::mt19937 gen(1);
  std::vector<std::uint32_t> off(kN + 1), idx;
  for (std::uint32_t i = 0; i < kN; ++i) {
    off[i] = static_cast<std::uint32_t>(idx.size());
    for (std::uint32_t r = 0; r < kRuns; ++r) {
      const std::int64_t s = std::clamp<std::int64_t>(std::int64_t{i} + std::int64_t(gen() % 800) - 400, 0, kN - kRun);
      for (std::uint32_t q = 0; q < kRun; ++q) idx.push_back(static_cast<std::uint32_t>(s) + q);
    }
  }
  off[kN] = static_cast<std::uint32_t>(idx.size());
  std::vector<float> field[kF];
  std::vector<float> coef(idx.size());  // float, as the solver's coefficients
  std::vector<detail::Record> records(kN), scratch(16);  // scratch: 16 fields of a block of 16 partners
  std::vector<Vec3> x3(kN);
  std::vector<Vec3Padded> x4(kN);
  for (std::size_t c = 0; c < kF; ++c) {
    field[c].resize(kN);
    for (std::uint32_t j = 0; j < kN; ++j) records[j].v[c] = field[c][j] = 1e-3f * static_cast<float>(gen() % 1000);
  }
  for (float& w : coef) w = 1e-3f * static_cast<float>(gen() % 1000);
  for (std::uint32_t j = 0; j < kN; ++j) x4[j].v = x3[j] = Vec3{field[0][j], field[1][j], field[2][j]};
  const std::uint32_t* I = idx.data();
  const std::uint32_t* O = off.data();
  const float* C = coef.data();
  double check = 0;
  const auto best_ns = [&](auto walk) {
    double best = 1e30;
    for (int rep = 0; rep < 7; ++rep) {
      const auto t0 = clk::now();
      check += walk();
      best = std::min(best, std::chrono::duration<double>(clk::now() - t0).count());
    }
    return 1e9 * best / static_cast<double>(idx.size());
  };
  // The same sum of 8 products of field pairs in both walks.
  emit("loads_gather16f_ns", best_ns([&] {
    const float* f[kF];
    for (std::size_t c = 0; c < kF; ++c) f[c] = field[c].data();
    double total = 0;
    for (std::uint32_t i = 0; i < kN; ++i) {
      float s = 0;
#pragma omp simd reduction(+ : s)
      for (std::uint32_t k = O[i]; k < O[i + 1]; ++k) {
        const std::uint32_t j = I[k];
        s += f[0][j] * f[1][j] + f[2][j] * f[3][j] + f[4][j] * f[5][j] + f[6][j] * f[7][j] + f[8][j] * f[9][j] +
             f[10][j] * f[11][j] + f[12][j] * f[13][j] + f[14][j] * f[15][j];
      }
      total += s;
    }
    return total;
  }));
  emit("loads_records16f_ns", best_ns([&] {
    float* S = scratch.data()->v;
    double total = 0;
    for (std::uint32_t i = 0; i < kN; ++i) {
      const std::uint32_t n = O[i + 1] - O[i];
      float s = 0;
      for (std::uint32_t q = 0; q < n; q += 16) {  // a block at a time, as the rate pass
        const std::uint32_t m = std::min<std::uint32_t>(16, n - q);
        if (O[i] + q + 16 > idx.size()) break;  // (the list's last entries: not worth a padded copy here)
        detail::gather_record_block(records.data(), I + O[i] + q, S);
#pragma omp simd reduction(+ : s)
        for (std::uint32_t l = 0; l < m; ++l) {
          float t = 0;
          for (std::size_t c = 0; c < kF; c += 2) t += S[c * 16 + l] * S[(c + 1) * 16 + l];
          s += t;
        }
      }
      total += s;
    }
    return total;
  }));
  emit("loads_gather3_ns", best_ns([&] {
    const double* X = &x3.data()->x;
    double total = 0;
    for (std::uint32_t i = 0; i < kN; ++i) {
      double sx = 0, sy = 0, sz = 0;
#pragma omp simd reduction(+ : sx, sy, sz)
      for (std::uint32_t k = O[i]; k < O[i + 1]; ++k) {
        const std::uint32_t j3 = 3 * I[k];
        sx += C[k] * X[j3]; sy += C[k] * X[j3 + 1]; sz += C[k] * X[j3 + 2];
      }
      total += sx + sy + sz;
    }
    return total;
  }));
  emit("loads_padded3_ns", best_ns([&] {
    double total = 0;
    for (std::uint32_t i = 0; i < kN; ++i) {
      const Vec3 s = detail::padded_row_sum(C, I, O[i], O[i + 1], x4.data());
      total += s.x + s.y + s.z;
    }
    return total;
  }));
  if (check == 42.0) std::puts("");  // keeps the walks alive
}

}  // namespace

HostProbe probe_host() {
  // Means of 5 short runs (a host that takes a vCPU away now and then shows in the mean, not in the best):
  // the FMA chains, about 2 ms per run at 100 GFLOP/s, and a triad over 3 x 8 MiB (beyond the two cores'
  // L2, within a share of L3 or memory, as the flume's list and records are).
  constexpr int kReps = 5;
  const long iters = 400'000;
  const long n = 1L << 20;
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
  for (long i = 0; i < n; ++i) { a[i] = 0; b[i] = 1; c[i] = 2; }
  const auto fma_mean = [&](int threads) {
    double sum = 0;
    for (int r = 0; r < kReps; ++r) sum += all_threads(threads, 1, [&] { return fma_vector_rate(iters); });
    return sum / kReps;
  };
  const auto triad_mean = [&](int threads) {
    double sum = 0;
    for (int r = 0; r < kReps; ++r) {
      const auto t0 = clk::now();
#pragma omp parallel for num_threads(threads) schedule(static)
      for (long i = 0; i < n; ++i) a[i] = b[i] + 1.5 * c[i];
      sum += 24.0 * static_cast<double>(n) / std::chrono::duration<double>(clk::now() - t0).count();
    }
    return sum / kReps;
  };
  // One cache line handed back and forth between the two threads: the one-way latency of a store seen by
  // the other core (what every barrier and every partner written by the other thread pays).
  const auto handoff_ns = [] {
    constexpr long kTrips = 20000;
    alignas(64) std::atomic<long> flag{0};
    double ns = 0;
#pragma omp parallel num_threads(2)
    {
      const long me = omp_get_thread_num();
      if (omp_get_num_threads() == 2) {
#pragma omp barrier
        const auto t0 = clk::now();
        for (long k = me; k < 2 * kTrips; k += 2) {
          while (flag.load(std::memory_order_acquire) != k) {}
          flag.store(k + 1, std::memory_order_release);
        }
        if (me == 0) ns = 1e9 * std::chrono::duration<double>(clk::now() - t0).count() / (2.0 * kTrips);
      }
    }
    return ns;
  };
  HostProbe h;
  h.handoff_ns = handoff_ns();
  h.fma_1t = fma_mean(1);
  h.fma_2t = fma_mean(2);
  h.triad_1t = triad_mean(1);
  h.triad_2t = triad_mean(2);
  if (a[n / 2] < 0) std::puts("");
  return h;
}

int child_floor(const std::vector<std::string>& args) {
  int threads = 1;
  long n = 1L << 23;  // 8 Mi doubles = 64 MiB per array, far beyond the caches
  for (std::size_t k = 0; k + 1 < args.size(); k += 2) {
    if (args[k] == "--threads") threads = int_option("--threads", args[k + 1], 1, 1024);
    else if (args[k] == "--elements") n = int_option("--elements", args[k + 1], 1000, 1 << 28);
  }
  // STREAM triad a = b + s c, first touch by the same static schedule as the timed loop. Bytes counted as
  // STREAM does (24 per element: two reads, one write; the write-allocate read is not counted).
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long i = 0; i < n; ++i) { a[i] = 0; b[i] = 1; c[i] = 2; }
  std::vector<double> rates;
  for (int r = 0; r < 12; ++r) {
    const double s = 1.0 + 1e-6 * r;
    const auto t0 = clk::now();
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
    rates.push_back(24.0 * static_cast<double>(n) / std::chrono::duration<double>(clk::now() - t0).count());
  }
  if (a[n / 2] < 0) std::puts("");
  emit("triad_best_Bps", *std::max_element(rates.begin() + 2, rates.end()));
  emit("triad_median_Bps", median(std::vector<double>(rates.begin() + 2, rates.end())));
  const long iters = 20'000'000;  // about 0.1 s per thread at 100 GFLOP/s
  emit("fma_vector_flops", all_threads(threads, 5, [&] { return fma_vector_rate(iters); }));
  emit("fma_float_flops", all_threads(threads, 5, [&] { return fma_float_rate(iters); }));
  emit("fma_scalar_flops", all_threads(threads, 5, [&] { return fma_scalar_rate(iters / 4); }));
  if (threads == 1) partner_load_rates();
  return 0;
}

}  // namespace snowsph::cli::bench
