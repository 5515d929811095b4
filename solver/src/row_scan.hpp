// The vectorised test at the heart of both neighbour paths (internal to the library): which points of a few
// runs of consecutive grid slots lie within a radius of a point. Used by CellScan at every evaluation and by
// NeighborhoodSearch::find_neighbors() to build the Verlet list.
//
// Positions are single precision in slot order (structure of arrays), so a run is read as contiguous memory,
// 16 slots at a time with AVX-512; the hits' point indices are compressed in a register and stored as one
// vector (the compressing store to memory is microcoded and slow on AMD Zen 4), so `out` needs 16 spare
// entries beyond the candidates. The caller chooses a radius that covers the float rounding (margin_for()).
#pragma once
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <vector>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "snowsph/neighbor_search.hpp"

namespace snowsph::detail {

struct RowScan {
  const float* xs;            // slot k: position of point order[k], m, relative to some origin
  const float* ys;
  const float* zs;
  const std::uint8_t* fluid;  // slot k: 1 for a fluid point; 16 readable bytes past the last slot
  const std::uint32_t* order; // slot k -> point index
  float r2;                   // squared radius, m^2
  float period[3], inv_period[3];  // per axis; 0 and 0 when not periodic
  // With `doubt` given to scan_rows(): hits closer than this (squared, m^2) are certain, the others are
  // marked for an exact test (the radius less the rounding margin: most hits need none).
  float r2_certain = 0;
};

// The radius enlargement that makes a float test find every pair a double test finds: 8 float epsilons of
// the largest coordinate magnitude (relative to the origin).
inline double margin_for(double max_coordinate) { return 8.0 * FLT_EPSILON * max_coordinate; }

// xs, ys, zs (resized) <- points[order[k]] - origin in single precision, slot k; returns the largest
// coordinate magnitude (for margin_for()).
inline double slot_positions(const std::vector<Vec3>& points, const std::vector<std::uint32_t>& order,
                             const Vec3& origin, std::vector<float>& xs, std::vector<float>& ys,
                             std::vector<float>& zs, int threads) {
  const std::size_t n = order.size();
  xs.resize(n); ys.resize(n); zs.resize(n);
  double extent = 0;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(max : extent)
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 p = points[order[k]] - origin;
    xs[k] = static_cast<float>(p.x); ys[k] = static_cast<float>(p.y); zs[k] = static_cast<float>(p.z);
    extent = std::max({extent, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  }
  return extent;
}

// The periods of a search's axes and their inverses in single precision (0 and 0 where not periodic).
inline void set_periods(const Vec3& L, float period[3], float inv_period[3]) {
  for (int a = 0; a < 3; ++a) {
    period[a] = static_cast<float>(L[a]);
    inv_period[a] = L[a] > 0 ? static_cast<float>(1.0 / L[a]) : 0.0f;
  }
}

// Writes the indices of the points in `ranges` within the radius of (px, py, pz), except `self` (and except
// non-fluid points when fluid_only), in slot order; returns their number. With `doubt` (16 spare entries too),
// doubt[q] is 1 where hit q lies no closer than s.r2_certain (an exact test decides), else 0.
template <bool Periodic>
inline std::size_t scan_rows(const RowScan& s, const NeighborhoodSearch::SlotRange* ranges, int nr, float px,
                             float py, float pz, std::uint32_t self, bool fluid_only, std::uint32_t* out,
                             std::uint32_t* doubt = nullptr) {
  std::size_t m = 0;
#if defined(__AVX512F__)
  const __m512 vx = _mm512_set1_ps(px), vy = _mm512_set1_ps(py), vz = _mm512_set1_ps(pz), vr = _mm512_set1_ps(s.r2);
  const __m512 vcertain = _mm512_set1_ps(s.r2_certain);
  const __m512i vself = _mm512_set1_epi32(static_cast<int>(self));
  // round(d / L) to the nearest integer; the masked form, since GCC 12 warns about the plain one's undefined source.
  const auto round = [](__m512 a) {
    return _mm512_mask_roundscale_ps(a, __mmask16(0xFFFF), a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  };
  for (int r = 0; r < nr; ++r) {
    for (std::uint32_t k = ranges[r].begin; k < ranges[r].end; k += 16) {
      const std::uint32_t left = ranges[r].end - k;
      const __mmask16 lanes = left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1);
      __m512 dx = _mm512_sub_ps(vx, _mm512_maskz_loadu_ps(lanes, s.xs + k));
      __m512 dy = _mm512_sub_ps(vy, _mm512_maskz_loadu_ps(lanes, s.ys + k));
      __m512 dz = _mm512_sub_ps(vz, _mm512_maskz_loadu_ps(lanes, s.zs + k));
      if constexpr (Periodic) {  // minimum image: d -= L round(d / L); L = 1/L = 0 on the other axes
        dx = _mm512_fnmadd_ps(_mm512_set1_ps(s.period[0]), round(_mm512_mul_ps(dx, _mm512_set1_ps(s.inv_period[0]))), dx);
        dy = _mm512_fnmadd_ps(_mm512_set1_ps(s.period[1]), round(_mm512_mul_ps(dy, _mm512_set1_ps(s.inv_period[1]))), dy);
        dz = _mm512_fnmadd_ps(_mm512_set1_ps(s.period[2]), round(_mm512_mul_ps(dz, _mm512_set1_ps(s.inv_period[2]))), dz);
      }
      const __m512 d2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
      const __m512i j = _mm512_maskz_loadu_epi32(lanes, s.order + k);
      __mmask16 hit = _mm512_mask_cmp_ps_mask(lanes, d2, vr, _CMP_LT_OQ) & _mm512_cmpneq_epi32_mask(j, vself);
      if (fluid_only)
        hit &= _mm_cmpneq_epi8_mask(_mm_loadu_si128(reinterpret_cast<const __m128i*>(s.fluid + k)), _mm_setzero_si128());
      _mm512_storeu_si512(out + m, _mm512_maskz_compress_epi32(hit, j));
      if (doubt) {
        const __mmask16 far = _mm512_mask_cmp_ps_mask(hit, d2, vcertain, _CMP_GE_OQ);
        _mm512_storeu_si512(doubt + m, _mm512_maskz_compress_epi32(hit, _mm512_maskz_set1_epi32(far, 1)));
      }
      m += static_cast<std::size_t>(__builtin_popcount(hit));
    }
  }
#else
  for (int r = 0; r < nr; ++r)
    for (std::uint32_t k = ranges[r].begin; k < ranges[r].end; ++k) {
      float d[3] = {px - s.xs[k], py - s.ys[k], pz - s.zs[k]};
      if constexpr (Periodic)
        for (int a = 0; a < 3; ++a) d[a] -= s.period[a] * std::nearbyint(d[a] * s.inv_period[a]);
      const float d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      const bool hit = d2 < s.r2 && s.order[k] != self && (!fluid_only || s.fluid[k]);
      out[m] = s.order[k];
      if (doubt) doubt[m] = d2 >= s.r2_certain;
      m += hit;
    }
#endif
  return m;
}

}  // namespace snowsph::detail
