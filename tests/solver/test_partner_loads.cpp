// The partner loaders of snowsph/partner_loads.hpp against the direct loops they replace: every row length
// around the vector width (0 to 19 entries), partners in any order and repeated, records at any index.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "snowsph/partner_loads.hpp"

namespace snowsph {
namespace {

TEST(PartnerLoads, RecordsCopiedFieldByFieldForAnyRowLength) {
  constexpr std::size_t kParticles = 57;
  // Two records per particle, as the Simulation keeps them; every value distinct.
  std::vector<detail::Record> rec(2 * kParticles);
  for (std::size_t j = 0; j < rec.size(); ++j)
    for (int c = 0; c < 8; ++c) rec[j].v[c] = 1000.0 * static_cast<double>(j) + c + 0.25;
  std::mt19937 gen(7);
  std::uniform_int_distribution<std::uint32_t> pick(0, kParticles - 1);
  for (std::size_t n = 0; n < 20; ++n) {
    std::vector<std::uint32_t> idx(n);
    for (auto& j : idx) j = pick(gen);
    const std::size_t stride = detail::scratch_stride(n);
    ASSERT_GE(stride, n);
    ASSERT_EQ(stride % 8, 0u);
    for (int second = 0; second < 2; ++second) {
      std::vector<detail::Record> out(stride);  // 8 fields of stride doubles, 64-byte aligned
      double* o = out.data()->v;
      detail::gather_records(rec.data()->v + 8 * second, 16, idx.data(), n, o, stride);
      for (std::size_t q = 0; q < n; ++q)
        for (int c = 0; c < 8; ++c)
          ASSERT_EQ(o[c * stride + q], rec[2 * idx[q] + second].v[c]) << "n " << n << " q " << q << " c " << c;
    }
  }
}

TEST(PartnerLoads, PaddedRowSumIsTheDirectSumForAnyRowLength) {
  constexpr std::size_t kParticles = 41;
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::uniform_int_distribution<std::uint32_t> pick(0, kParticles - 1);
  std::vector<Vec3Padded> x(kParticles);
  for (auto& p : x) p.v = Vec3{val(gen), val(gen), val(gen)};
  for (std::uint32_t n = 0; n < 20; ++n) {
    // A row inside a longer list: entries [3, 3 + n).
    std::vector<std::uint32_t> idx(n + 6);
    std::vector<double> c(n + 6);
    for (auto& j : idx) j = pick(gen);
    for (auto& w : c) w = val(gen);
    Vec3 direct;
    double scale = 0;
    for (std::uint32_t k = 3; k < 3 + n; ++k) {
      direct += c[k] * x[idx[k]].v;
      scale += std::abs(c[k]) * norm(x[idx[k]].v);
    }
    const Vec3 s = detail::padded_row_sum(c.data(), idx.data(), 3, 3 + n, x.data());
    // The four partial sums reorder the additions: equal to rounding.
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(s[a], direct[a], 1e-15 * (1 + scale)) << "n " << n << " axis " << a;
  }
}

}  // namespace
}  // namespace snowsph
