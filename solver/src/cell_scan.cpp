#include "snowsph/cell_scan.hpp"

#include <algorithm>
#include <cmath>

#include "row_scan.hpp"

namespace snowsph {

void CellScan::rebin(const NeighborhoodSearch& search, const std::vector<std::uint8_t>& fluid_mask) {
  search_ = &search;
  const auto& order = search.cell_order();
  fluid_.resize(order.size() + 16);  // 16 spare slots: the vector loop reads whole groups of 16 flags
  for (std::size_t k = 0; k < order.size(); ++k) fluid_[k] = fluid_mask[order[k]];
  std::fill(fluid_.begin() + static_cast<std::ptrdiff_t>(order.size()), fluid_.end(), 0);
  capacity_ = 27 * search.max_cell_count() + 16;  // at most 3^3 cells, none fuller than the fullest; 16 spare
  origin_ = search.domain().min;
  detail::set_periods(search.periods(), period_, inv_period_);
}

void CellScan::refresh(const std::vector<Vec3>& x, int threads) {
  const double extent = detail::slot_positions(x, search_->cell_order(), origin_, xs_, ys_, zs_, threads);
  const double r = radius_ + detail::margin_for(extent);
  r2_ = static_cast<float>(r * r);
  // Cells are skipped by their gap from the point *now*, but a neighbour sits in the cell it was binned in,
  // up to half the skin (the grid's radius minus ours) from where it is now.
  reach_ = 0.5 * (radius_ + search_->radius()) + (r - radius_);
}

std::size_t CellScan::neighbors(std::size_t i, const Vec3& xi, bool fluid_only, std::uint32_t* out) const {
  NeighborhoodSearch::SlotRange ranges[NeighborhoodSearch::kMaxRanges];
  const int nr = search_->candidate_ranges(xi, reach_, ranges);
  const detail::RowScan s{xs_.data(), ys_.data(), zs_.data(), fluid_.data(), search_->cell_order().data(), r2_,
                          {period_[0], period_[1], period_[2]}, {inv_period_[0], inv_period_[1], inv_period_[2]}};
  const Vec3 p = xi - origin_;
  const float px = static_cast<float>(p.x), py = static_cast<float>(p.y), pz = static_cast<float>(p.z);
  const auto self = static_cast<std::uint32_t>(i);
  return search_->any_periodic() ? detail::scan_rows<true>(s, ranges, nr, px, py, pz, self, fluid_only, out)
                                 : detail::scan_rows<false>(s, ranges, nr, px, py, pz, self, fluid_only, out);
}

}  // namespace snowsph
