// Sixteen floats as one value, for the rate pass's pair loops (rates_fused.cpp).
//
// Why not `omp simd` there: GCC 12 finishes every `omp simd reduction(+ : s)` by adding the 16 lanes of s
// one at a time, 15 dependent scalar additions per sum and row. The viscous loop has 14 sums, so a fluid row
// of five 16-pair blocks spent about as long adding up its lanes as computing one block (docs/performance-log.md,
// sessions 16 and 17). Written with these values, the sums stay in registers and lane_sums() adds N of them
// at once by halves: for 16 sums, 15 vector additions and 30 two-source shuffles instead of 225 additions.
//
// F16 is GCC's (and Clang's) generic vector type: + - * / and comparisons act lane by lane, `c ? a : b`
// selects lanes (c: a comparison's result), and the compiler emits AVX-512 instructions where they are
// compiled in and narrower ones elsewhere. The few operations C++ has no operator for (sqrt, max, rounding)
// are below, with AVX-512 intrinsics or a plain loop.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace snowsph::lanes {

constexpr std::size_t kLanes = 16;
using F16 = float __attribute__((vector_size(64)));
using I16 = std::int32_t __attribute__((vector_size(64)));  // a comparison's result: -1 (true) or 0 per lane

// p is 64-byte aligned (the rate pass's block of partners is: rates_fused.cpp).
inline F16 load(const float* p) {
  F16 v;
  std::memcpy(&v, __builtin_assume_aligned(p, 64), sizeof v);
  return v;
}
inline void store(float* p, F16 v) { std::memcpy(__builtin_assume_aligned(p, 64), &v, sizeof v); }
inline F16 splat(float s) { return F16{} + s; }
// Lanes 0 .. n-1 set, the rest clear.
inline I16 first(std::uint32_t n) {
  const I16 lane = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  return lane < static_cast<std::int32_t>(n);
}
// The first n lanes (n <= 16) to p, which need not be aligned.
inline void store_first(float* p, F16 v, std::size_t n) {
#if defined(__AVX512F__)
  _mm512_mask_storeu_ps(p, static_cast<__mmask16>((1u << n) - 1u), v);
#else
  std::memcpy(p, &v, n * sizeof(float));
#endif
}

#if defined(__AVX512F__)
// The zero-masking forms with every lane set are the plain instructions; GCC 12 warns about the undefined
// source register of the unmasked intrinsics (as in partner_loads.hpp).
constexpr __mmask16 kAll = 0xFFFF;
#endif

inline F16 sqrt(F16 x) {
#if defined(__AVX512F__)
  return _mm512_maskz_sqrt_ps(kAll, x);
#else
  for (std::size_t l = 0; l < kLanes; ++l) x[l] = std::sqrt(x[l]);
  return x;
#endif
}
// std::max's lane by lane: b where a < b, else a.
inline F16 max(F16 a, F16 b) { return a < b ? b : a; }
// Rounded to the nearest integer, ties to even (std::nearbyint in the default rounding mode).
inline F16 nearbyint(F16 x) {
#if defined(__AVX512F__)
  return _mm512_maskz_roundscale_ps(kAll, x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
#else
  for (std::size_t l = 0; l < kLanes; ++l) x[l] = std::nearbyint(x[l]);
  return x;
#endif
}

// Pairs of lanes combined: a's and b's halves added, a's into the low half of the result, b's into the high
// half (each half then holds the partial sums of one input over half as many lanes).
inline F16 fold8(F16 a, F16 b) {
  return __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23) +
         __builtin_shufflevector(a, b, 8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26, 27, 28, 29, 30, 31);
}
// Inputs of two groups of 8 lanes each (fold8's output): four groups of 4.
inline F16 fold4(F16 a, F16 b) {
  return __builtin_shufflevector(a, b, 0, 1, 2, 3, 8, 9, 10, 11, 16, 17, 18, 19, 24, 25, 26, 27) +
         __builtin_shufflevector(a, b, 4, 5, 6, 7, 12, 13, 14, 15, 20, 21, 22, 23, 28, 29, 30, 31);
}
inline F16 fold2(F16 a, F16 b) {
  return __builtin_shufflevector(a, b, 0, 1, 4, 5, 8, 9, 12, 13, 16, 17, 20, 21, 24, 25, 28, 29) +
         __builtin_shufflevector(a, b, 2, 3, 6, 7, 10, 11, 14, 15, 18, 19, 22, 23, 26, 27, 30, 31);
}
inline F16 fold1(F16 a, F16 b) {
  return __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30) +
         __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
}

// out[n] = the sum of the 16 lanes of s[n], for n < N (N <= 16; missing inputs count as zero); out holds N
// floats. Lane l of a sum is added as ((l + l^8) + (l^4 ..)) ..: the same tree for every sum, so a result
// depends on the lanes' values only, not on N or on the sum's place.
template <std::size_t N>
inline void lane_sums(const F16 (&s)[N], float* out) {
  static_assert(N >= 1 && N <= 16);
  const auto at = [&](std::size_t n) { return n < N ? s[n] : F16{}; };
  F16 a[8], b[4], c[2];
  for (std::size_t n = 0; n < 8; ++n) a[n] = fold8(at(2 * n), at(2 * n + 1));
  for (std::size_t n = 0; n < 4; ++n) b[n] = fold4(a[2 * n], a[2 * n + 1]);
  for (std::size_t n = 0; n < 2; ++n) c[n] = fold2(b[2 * n], b[2 * n + 1]);
  const F16 all = fold1(c[0], c[1]);  // lane n: sum n
  for (std::size_t n = 0; n < N; ++n) out[n] = all[n];
}

// The sum of one value's 16 lanes, by the same tree as lane_sums().
inline float lane_sum(F16 s) {
  const F16 z{};
  const F16 a = fold8(s, z), b = fold4(a, z), c = fold2(b, z), d = fold1(c, z);
  return d[0];
}

}  // namespace snowsph::lanes
