// Random point sets for the neighbour-search tests.
#pragma once
#include <random>
#include <vector>

#include "snowsph/neighbor_search.hpp"

namespace snowsph::test {

// n points uniform in box b (the first dim coordinates; the rest 0), reproducible from seed.
inline std::vector<Vec3> random_points(std::size_t n, const Box& b, int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Vec3> p(n);
  for (auto& x : p)
    for (int a = 0; a < dim; ++a) x[a] = std::uniform_real_distribution<double>(b.min[a], b.max[a])(rng);
  return p;
}

}  // namespace snowsph::test
