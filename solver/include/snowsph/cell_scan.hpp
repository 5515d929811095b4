// Neighbours without a stored list: each evaluation scans the cells of the neighbour grid afresh.
//
// Why: a Verlet list is most of a simulation's memory (4 B per pair with the skin: 280 B per particle at
// 70-80 neighbours, about half of the total; docs/performance.md). The scan keeps 13 B per particle instead:
// the positions in single precision and a fluid flag, both in the grid's slot order, so that the candidates
// of a particle - the 3^dim cells around it, merged into at most 9 runs of consecutive slots - are read as
// contiguous arrays, 16 at a time (AVX-512), and the ones within the radius written out by a compressing
// store. The price is that test, twice per step, in place of one list build every few steps.
//
// The test is made in single precision with the radius enlarged by a margin that covers its rounding (8
// float epsilons of the largest coordinate), so every pair closer than the radius in double precision is found;
// the few found beyond it are harmless to the SPH sums, whose kernel is exactly zero there.
// Not thread-safe for refresh()/rebin(); neighbors() may be called from many threads at once.
#pragma once
#include <cstdint>
#include <vector>

#include "snowsph/neighbor_search.hpp"
#include "snowsph/vec.hpp"

namespace snowsph {

class CellScan {
 public:
  // radius: the interaction radius (2h), not the grid's (which carries the skin).
  explicit CellScan(double radius) : radius_(radius) {}
  // After every binning (search.update()): the slots' fluid flags and the bound on candidates.
  void rebin(const NeighborhoodSearch& search, const std::vector<std::uint8_t>& fluid_mask);
  // Before every evaluation: the positions, in slot order (x may have moved since rebin(), by less than the
  // grid's skin).
  void refresh(const std::vector<Vec3>& x, int threads);
  // Writes to out the indices j != i within the radius of point i at xi (fluid points only if fluid_only) in
  // slot order; returns their number. out must hold capacity() entries.
  std::size_t neighbors(std::size_t i, const Vec3& xi, bool fluid_only, std::uint32_t* out) const;
  std::size_t capacity() const { return capacity_; }

 private:
  double radius_;
  const NeighborhoodSearch* search_ = nullptr;
  std::vector<float> xs_, ys_, zs_;   // slot k: position of point cell_order()[k] - domain min, m
  std::vector<std::uint8_t> fluid_;   // slot k: 1 for a fluid point
  double reach_ = 0;                  // the farthest cell that may hold a neighbour, m
  float r2_ = 0;                      // its square
  float period_[3] = {0, 0, 0}, inv_period_[3] = {0, 0, 0};
  Vec3 origin_{};
  std::size_t capacity_ = 0;
};

}  // namespace snowsph
