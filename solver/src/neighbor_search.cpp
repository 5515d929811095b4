#include "snowsph/neighbor_search.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace snowsph {

NeighborhoodSearch::NeighborhoodSearch(double radius, const Box& domain, std::array<bool, 3> periodic, int dim)
    : radius_(radius), domain_(domain), dim_(dim) {
  if (!(radius > 0)) throw std::invalid_argument("neighbour search radius must be positive");
  for (int a = 0; a < 3; ++a) {
    const double len = domain.max[a] - domain.min[a];
    if (a >= dim) { n_[a] = 1; inv_cell_[a] = 0; continue; }
    if (!(len > 0)) throw std::invalid_argument("neighbour search domain must have positive extent");
    // Cells no smaller than the radius, so the 3^dim block around a point's cell holds all its neighbours.
    // Cap the count so a huge, sparse domain cannot exhaust memory (a coarser grid is still correct).
    n_[a] = std::clamp(static_cast<int>(std::floor(len / radius)), 1, 1 << 12);
    inv_cell_[a] = n_[a] / len;
    if (periodic[a]) {
      if (n_[a] < 3)
        throw std::invalid_argument("periodic axis " + std::to_string(a) + " must span at least 3 search radii");
      period_[a] = len;
    }
  }
  const std::size_t ncells = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  if (ncells > (std::size_t{1} << 27)) throw std::invalid_argument("neighbour grid too large");
  cell_start_.assign(ncells + 1, 0);
}

std::array<int, 3> NeighborhoodSearch::cell_of(const Vec3& p) const {
  std::array<int, 3> c{0, 0, 0};
  for (int a = 0; a < dim_; ++a) {
    const double f = (p[a] - domain_.min[a]) * inv_cell_[a];
    // NaN or far-away points land in an edge cell; the solver's checks report them separately.
    c[a] = f >= 0 ? (f < n_[a] ? static_cast<int>(f) : n_[a] - 1) : 0;
  }
  return c;
}

void NeighborhoodSearch::update(const std::vector<Vec3>& points, const std::vector<std::uint8_t>* include) {
  const std::size_t n = points.size();
  constexpr std::uint32_t kOut = 0xFFFFFFFFu;  // not binned
  point_cell_.resize(n);
  std::fill(cell_start_.begin(), cell_start_.end(), 0u);
  std::size_t binned = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (include && !(*include)[i]) { point_cell_[i] = kOut; continue; }
    const auto c = cell_of(points[i]);
    point_cell_[i] = static_cast<std::uint32_t>(linear(c[0], c[1], c[2]));
    ++cell_start_[point_cell_[i] + 1];
    ++binned;
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  // Counting sort: stable, so points within a cell keep their relative order (deterministic neighbour order).
  sorted_.resize(binned);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (point_cell_[i] != kOut) sorted_[fill[point_cell_[i]]++] = static_cast<std::uint32_t>(i);
}

void NeighborhoodSearch::mark_reachable(const std::vector<Vec3>& points, const std::vector<std::uint8_t>& source,
                                        std::vector<std::uint8_t>& mark) const {
  const std::size_t n = points.size();
  cell_flag_.assign(cell_start_.size() - 1, 0);
  // Flag the 3^dim block of cells around every source point: exactly the cells whose points a source can reach.
  for (std::size_t i = 0; i < n; ++i)
    if (source[i]) for_each_cell_around(cell_of(points[i]), [&](std::size_t cell) { cell_flag_[cell] = 1; });
  mark.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = cell_of(points[i]);
    mark[i] = source[i] || cell_flag_[linear(c[0], c[1], c[2])];
  }
}

void NeighborhoodSearch::find_neighbors(const std::vector<Vec3>& points, NeighborList& out, int threads,
                                        const std::vector<std::uint8_t>* wanted,
                                        const std::vector<std::uint8_t>* passive) const {
  const std::size_t n = points.size();
  out.offset.assign(n + 1, 0);
  const double r2 = radius_ * radius_;
  const int nt = std::max(1, threads);
  // Each thread fills a contiguous range of points into its own buffer; buffers are concatenated in order,
  // so the list is identical whatever the thread count.
  auto& buf = buf_;
  if (static_cast<int>(buf.size()) < nt) buf.resize(nt);
  for (auto& b : buf) b.clear();  // the runtime may grant fewer threads than asked
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int tn = omp_get_num_threads();
    const std::size_t lo = n * t / tn, hi = n * (t + 1) / tn;
    auto& mine = buf[t];
    for (std::size_t i = lo; i < hi; ++i) {
      const std::size_t start = mine.size();
      const bool i_passive = passive && (*passive)[i];
      if ((!wanted || (*wanted)[i]) && !i_passive) {
        for_each_cell_around(cell_of(points[i]), [&](std::size_t cell) {
          for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
            const std::uint32_t j = sorted_[k];
            if (j == i) continue;
            const Vec3 d = displacement(points[i], points[j]);
            if (dot(d, d) < r2) mine.push_back(j);
          }
        });
      }
      out.offset[i + 1] = static_cast<std::uint32_t>(mine.size() - start);
    }
  }
  if (!passive) {
    for (std::size_t i = 0; i < n; ++i) out.offset[i + 1] += out.offset[i];
    if (out.offset[n] > 0xFFFFFFF0u) throw std::overflow_error("neighbour list exceeds 32-bit indexing");
    out.index.resize(out.offset[n]);
    std::size_t pos = 0;
    for (const auto& b : buf) {
      std::copy(b.begin(), b.end(), out.index.begin() + static_cast<std::ptrdiff_t>(pos));
      pos += b.size();
    }
    return;
  }
  // Passive points were not searched (scanning 3^dim cells for each of many wall particles would cost more
  // than all the fluid); their lists are the transpose of the active points' passive neighbours.
  const auto& pas = *passive;
  std::vector<std::uint32_t>& active_count = scratch_a_;  // list length of each searched point
  std::vector<std::uint32_t>& fill = scratch_b_;          // next free slot of each passive point's list
  active_count.assign(out.offset.begin() + 1, out.offset.end());
  fill.assign(n, 0);
  for (const auto& b : buf)
    for (const std::uint32_t j : b)
      if (pas[j]) ++fill[j];
  for (std::size_t i = 0; i < n; ++i) out.offset[i + 1] = out.offset[i] + (pas[i] ? fill[i] : active_count[i]);
  if (out.offset[n] > 0xFFFFFFF0u) throw std::overflow_error("neighbour list exceeds 32-bit indexing");
  out.index.resize(out.offset[n]);
  for (std::size_t i = 0; i < n; ++i) fill[i] = out.offset[i];
  // The buffers hold the searched points' lists in point order; copy each and append its point to the lists
  // of its passive neighbours, so every list's order is fixed whatever the thread count.
  std::size_t i = 0;
  for (const auto& b : buf)
    for (std::size_t k = 0; k < b.size();) {
      while (active_count[i] == 0) ++i;
      for (std::uint32_t q = 0; q < active_count[i]; ++q, ++k) {
        const std::uint32_t j = b[k];
        out.index[out.offset[i] + q] = j;
        if (pas[j]) out.index[fill[j]++] = static_cast<std::uint32_t>(i);
      }
      ++i;
    }
}

}  // namespace snowsph
