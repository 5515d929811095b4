// Reading the partners of a neighbour row without gather instructions.
//
// Why: the pair loops of rates_fused.cpp read up to 15 fields of each partner j = list[k], and the implicit
// solve's product reads 3. Read through the index, each field is one element of a gather instruction, and
// on this machine (AMD Zen 5) a gather costs about 0.35 ns per element whatever the element's type
// (docs/performance.md, session 9, microbenchmarks: 2.75 ns per list entry for 8 double fields by gathers,
// 1.10 ns through gather_records(); 1.7 ns per entry for a 3-vector product by gathers, 0.64 ns by
// padded_row_sum()). Both functions below load a partner's fields as one contiguous block instead:
// - gather_records(): each particle keeps the fields its partners read in records of 8 doubles (one cache
//   line); a row's records are copied into a structure of arrays by one 64-byte load per record and an
//   8 x 8 transpose in registers. The pair loops then read consecutive memory, which the compiler vectorises
//   with plain loads.
// - padded_row_sum(): the 3-vectors are kept on 32 bytes each; one 256-bit load and one FMA per entry.
// Where AVX-512 (AVX2 and FMA for the second) is not compiled in, plain loops do the same.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#include <immintrin.h>
#endif

#include "snowsph/vec.hpp"

namespace snowsph::detail {

constexpr std::size_t kRecord = 8;  // doubles per record

// One record: a cache line of its own (gather_records() loads it with an aligned 64-byte load).
struct alignas(64) Record { double v[kRecord]; };

// The rows' scratch: field c of entry q at out[c * stride + q]; stride >= n rounded up to 8 (gather_records()
// writes whole blocks of 8), and out 64-byte aligned with stride a multiple of 8, so each field's array is
// aligned too.
inline std::size_t scratch_stride(std::size_t max_row) { return (max_row + 7) / 8 * 8 + 8; }

// out[c * stride + q] = rec[step * idx[q] + c] for q < n, c < 8 (step: doubles from one particle's record to
// the next; a multiple of 8, each record on a 64-byte line of its own).
inline void gather_records(const double* rec, std::size_t step, const std::uint32_t* idx, std::size_t n,
                           double* out, std::size_t stride) {
  std::size_t q = 0;
#if defined(__AVX512F__)
  // Lanes: after the loads v[l] = record of entry q + l. unpacklo/hi pair up entries (0,1), (2,3), ...
  // field by field; permutex2var and shuffle_f64x2 then bring each field's 8 entries into one register.
  const __m512i lo = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0), hi = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
  // The last block is a whole one too: its lanes past n repeat the row's last partner (stride leaves room
  // for them, and no loop reads them), which costs less than copying the tail field by field.
  for (; q < n; q += 8) {
    __m512d v[8];
    for (std::size_t l = 0; l < 8; ++l) v[l] = _mm512_load_pd(rec + step * idx[std::min(q + l, n - 1)]);
    // (The zero-masking forms with every lane set are the plain instructions; GCC 12 warns about the
    // undefined source register of the unmasked intrinsics.)
    constexpr __mmask8 all = 0xFF;
    const __m512d t0 = _mm512_maskz_unpacklo_pd(all, v[0], v[1]), t1 = _mm512_maskz_unpackhi_pd(all, v[0], v[1]);
    const __m512d t2 = _mm512_maskz_unpacklo_pd(all, v[2], v[3]), t3 = _mm512_maskz_unpackhi_pd(all, v[2], v[3]);
    const __m512d t4 = _mm512_maskz_unpacklo_pd(all, v[4], v[5]), t5 = _mm512_maskz_unpackhi_pd(all, v[4], v[5]);
    const __m512d t6 = _mm512_maskz_unpacklo_pd(all, v[6], v[7]), t7 = _mm512_maskz_unpackhi_pd(all, v[6], v[7]);
    const __m512d u0 = _mm512_permutex2var_pd(t0, lo, t2), u1 = _mm512_permutex2var_pd(t1, lo, t3);
    const __m512d u2 = _mm512_permutex2var_pd(t0, hi, t2), u3 = _mm512_permutex2var_pd(t1, hi, t3);
    const __m512d u4 = _mm512_permutex2var_pd(t4, lo, t6), u5 = _mm512_permutex2var_pd(t5, lo, t7);
    const __m512d u6 = _mm512_permutex2var_pd(t4, hi, t6), u7 = _mm512_permutex2var_pd(t5, hi, t7);
    double* o = out + q;
    _mm512_store_pd(o + 0 * stride, _mm512_maskz_shuffle_f64x2(all, u0, u4, 0x44));
    _mm512_store_pd(o + 1 * stride, _mm512_maskz_shuffle_f64x2(all, u1, u5, 0x44));
    _mm512_store_pd(o + 2 * stride, _mm512_maskz_shuffle_f64x2(all, u2, u6, 0x44));
    _mm512_store_pd(o + 3 * stride, _mm512_maskz_shuffle_f64x2(all, u3, u7, 0x44));
    _mm512_store_pd(o + 4 * stride, _mm512_maskz_shuffle_f64x2(all, u0, u4, 0xEE));
    _mm512_store_pd(o + 5 * stride, _mm512_maskz_shuffle_f64x2(all, u1, u5, 0xEE));
    _mm512_store_pd(o + 6 * stride, _mm512_maskz_shuffle_f64x2(all, u2, u6, 0xEE));
    _mm512_store_pd(o + 7 * stride, _mm512_maskz_shuffle_f64x2(all, u3, u7, 0xEE));
  }
#else
  for (; q < n; ++q) {
    const double* r = rec + step * idx[q];
    for (std::size_t c = 0; c < kRecord; ++c) out[c * stride + q] = r[c];
  }
#endif
}

// sum over k in [k0, k1) of c[k] x[idx[k]].v. Four partial sums (the FMA's latency), added at the end; the
// order of the additions is fixed by k, so the result does not depend on the thread.
inline Vec3 padded_row_sum(const double* c, const std::uint32_t* idx, std::uint32_t k0, std::uint32_t k1,
                           const Vec3Padded* x) {
#if defined(__AVX2__) && defined(__FMA__)
  static_assert(sizeof(Vec3Padded) == 32);
  const double* X = &x->v.x;
  __m256d s0 = _mm256_setzero_pd(), s1 = s0, s2 = s0, s3 = s0;
  std::uint32_t k = k0;
  for (; k + 4 <= k1; k += 4) {
    s0 = _mm256_fmadd_pd(_mm256_broadcast_sd(c + k), _mm256_load_pd(X + 4 * std::size_t{idx[k]}), s0);
    s1 = _mm256_fmadd_pd(_mm256_broadcast_sd(c + k + 1), _mm256_load_pd(X + 4 * std::size_t{idx[k + 1]}), s1);
    s2 = _mm256_fmadd_pd(_mm256_broadcast_sd(c + k + 2), _mm256_load_pd(X + 4 * std::size_t{idx[k + 2]}), s2);
    s3 = _mm256_fmadd_pd(_mm256_broadcast_sd(c + k + 3), _mm256_load_pd(X + 4 * std::size_t{idx[k + 3]}), s3);
  }
  for (; k < k1; ++k) s0 = _mm256_fmadd_pd(_mm256_broadcast_sd(c + k), _mm256_load_pd(X + 4 * std::size_t{idx[k]}), s0);
  alignas(32) double s[4];
  _mm256_store_pd(s, _mm256_add_pd(_mm256_add_pd(s0, s1), _mm256_add_pd(s2, s3)));
  return Vec3{s[0], s[1], s[2]};
#else
  Vec3 s[4];
  std::uint32_t k = k0;
  for (; k + 4 <= k1; k += 4)
    for (int u = 0; u < 4; ++u) s[u] += c[k + u] * x[idx[k + u]].v;
  for (; k < k1; ++k) s[0] += c[k] * x[idx[k]].v;
  return (s[0] + s[1]) + (s[2] + s[3]);
#endif
}

}  // namespace snowsph::detail
