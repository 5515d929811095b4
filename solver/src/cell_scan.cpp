#include "snowsph/cell_scan.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace snowsph {

void CellScan::rebin(const NeighborhoodSearch& search, const std::vector<std::uint8_t>& fluid_mask) {
  search_ = &search;
  const auto& order = search.cell_order();
  fluid_.resize(order.size() + 16);  // 16 spare slots: the vector loop reads whole groups of 16 flags
  for (std::size_t k = 0; k < order.size(); ++k) fluid_[k] = fluid_mask[order[k]];
  std::fill(fluid_.begin() + static_cast<std::ptrdiff_t>(order.size()), fluid_.end(), 0);
  capacity_ = 27 * search.max_cell_count() + 16;  // at most 3^3 cells, none fuller than the fullest; 16 spare
  const Box& D = search.domain();
  origin_ = D.min;
  const Vec3 size = D.size(), L = search.periods();
  const double extent = std::max({size.x, size.y, size.z});
  const double r = radius_ + 8.0 * FLT_EPSILON * extent;
  r2_ = static_cast<float>(r * r);
  // Cells are skipped by their distance from the point *now*, but a neighbour sits in the cell it was binned
  // in, up to half the skin (search radius - radius) from where it is: so cells within radius + skin / 2.
  reach_ = 0.5 * (radius_ + search.radius()) + (r - radius_);
  for (int a = 0; a < 3; ++a) {
    period_[a] = static_cast<float>(L[a]);
    inv_period_[a] = L[a] > 0 ? static_cast<float>(1.0 / L[a]) : 0.0f;
  }
}

void CellScan::refresh(const std::vector<Vec3>& x, int threads) {
  const auto& order = search_->cell_order();
  const std::size_t n = order.size();
  xs_.resize(n); ys_.resize(n); zs_.resize(n);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 p = x[order[k]] - origin_;
    xs_[k] = static_cast<float>(p.x); ys_[k] = static_cast<float>(p.y); zs_[k] = static_cast<float>(p.z);
  }
}

std::size_t CellScan::neighbors(std::size_t i, const Vec3& xi, bool fluid_only, std::uint32_t* out) const {
  return search_->any_periodic() ? scan<true>(i, xi, fluid_only, out) : scan<false>(i, xi, fluid_only, out);
}

template <bool Periodic>
std::size_t CellScan::scan(std::size_t i, const Vec3& xi, bool fluid_only, std::uint32_t* out) const {
  NeighborhoodSearch::SlotRange ranges[NeighborhoodSearch::kMaxRanges];
  const int nr = search_->candidate_ranges(xi, reach_, ranges);
  const std::uint32_t* order = search_->cell_order().data();
  const Vec3 p = xi - origin_;
  const float px = static_cast<float>(p.x), py = static_cast<float>(p.y), pz = static_cast<float>(p.z);
  std::size_t m = 0;
#if defined(__AVX512F__)
  const __m512 vx = _mm512_set1_ps(px), vy = _mm512_set1_ps(py), vz = _mm512_set1_ps(pz), vr = _mm512_set1_ps(r2_);
  const __m512i self = _mm512_set1_epi32(static_cast<int>(i));
  const __m512 Lx = _mm512_set1_ps(period_[0]), Ly = _mm512_set1_ps(period_[1]), Lz = _mm512_set1_ps(period_[2]);
  const __m512 iLx = _mm512_set1_ps(inv_period_[0]), iLy = _mm512_set1_ps(inv_period_[1]),
               iLz = _mm512_set1_ps(inv_period_[2]);
  // round(d / L) to the nearest integer; the masked form, since GCC 12 warns about the plain one's undefined source.
  const auto round = [](__m512 a) {
    return _mm512_mask_roundscale_ps(a, __mmask16(0xFFFF), a, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  };
  for (int r = 0; r < nr; ++r) {
    for (std::uint32_t k = ranges[r].begin; k < ranges[r].end; k += 16) {
      const std::uint32_t left = ranges[r].end - k;
      const __mmask16 lanes = left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1);
      __m512 dx = _mm512_sub_ps(vx, _mm512_maskz_loadu_ps(lanes, xs_.data() + k));
      __m512 dy = _mm512_sub_ps(vy, _mm512_maskz_loadu_ps(lanes, ys_.data() + k));
      __m512 dz = _mm512_sub_ps(vz, _mm512_maskz_loadu_ps(lanes, zs_.data() + k));
      if constexpr (Periodic) {  // minimum image: d -= L round(d / L), L = 0 (1/L = 0) on other axes
        dx = _mm512_fnmadd_ps(Lx, round(_mm512_mul_ps(dx, iLx)), dx);
        dy = _mm512_fnmadd_ps(Ly, round(_mm512_mul_ps(dy, iLy)), dy);
        dz = _mm512_fnmadd_ps(Lz, round(_mm512_mul_ps(dz, iLz)), dz);
      }
      const __m512 d2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
      const __m512i j = _mm512_maskz_loadu_epi32(lanes, order + k);
      __mmask16 hit = _mm512_mask_cmp_ps_mask(lanes, d2, vr, _CMP_LT_OQ) & _mm512_cmpneq_epi32_mask(j, self);
      if (fluid_only)
        hit &= _mm_cmpneq_epi8_mask(_mm_loadu_si128(reinterpret_cast<const __m128i*>(fluid_.data() + k)),
                                    _mm_setzero_si128());
      // Compress in a register and store all 16 lanes (out has 16 spare slots): the compressing store to
      // memory is microcoded and slow on AMD Zen 4.
      _mm512_storeu_si512(out + m, _mm512_maskz_compress_epi32(hit, j));
      m += static_cast<std::size_t>(__builtin_popcount(hit));
    }
  }
#else
  for (int r = 0; r < nr; ++r)
    for (std::uint32_t k = ranges[r].begin; k < ranges[r].end; ++k) {
      float d[3] = {px - xs_[k], py - ys_[k], pz - zs_[k]};
      if constexpr (Periodic)
        for (int a = 0; a < 3; ++a) d[a] -= period_[a] * std::nearbyint(d[a] * inv_period_[a]);
      const bool hit = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r2_ && order[k] != i && (!fluid_only || fluid_[k]);
      out[m] = order[k];
      m += hit;
    }
#endif
  return m;
}

template std::size_t CellScan::scan<true>(std::size_t, const Vec3&, bool, std::uint32_t*) const;
template std::size_t CellScan::scan<false>(std::size_t, const Vec3&, bool, std::uint32_t*) const;

}  // namespace snowsph
