// The partner loaders of snowsph/partner_loads.hpp against the direct loops they replace: every row length
// around the vector widths (0 to 39 entries for the records, 0 to 19 for the sums), partners in any order
// and repeated, records at any index.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "snowsph/partner_loads.hpp"

namespace snowsph {
namespace {

TEST(PartnerLoads, RecordsCopiedFieldByFieldForAnyRowLength) {
  constexpr std::size_t kParticles = 57;
  // One record per particle, as the Simulation keeps them; every value distinct (and exact in float).
  std::vector<detail::Record> rec(kParticles);
  for (std::size_t j = 0; j < rec.size(); ++j)
    for (std::size_t c = 0; c < detail::kRecord; ++c) rec[j].v[c] = 100.0f * static_cast<float>(j) + c + 0.25f;
  std::mt19937 gen(7);
  std::uniform_int_distribution<std::uint32_t> pick(0, kParticles - 1);
  for (std::size_t n = 0; n < 40; ++n) {
    std::vector<std::uint32_t> idx(n);
    for (auto& j : idx) j = pick(gen);
    const std::size_t stride = detail::scratch_stride(n);
    ASSERT_GE(stride, n);
    ASSERT_EQ(stride % 16, 0u);
    std::vector<detail::Record> out(stride);  // 16 fields of stride floats, 64-byte aligned
    float* o = out.data()->v;
    detail::gather_records(rec.data(), idx.data(), n, o, stride);
    for (std::size_t q = 0; q < n; ++q)
      for (std::size_t c = 0; c < detail::kRecord; ++c)
        ASSERT_EQ(o[c * stride + q], rec[idx[q]].v[c]) << "n " << n << " q " << q << " c " << c;
  }
}

TEST(PartnerLoads, PaddedRowSumIsTheDirectSumForAnyRowLength) {
  constexpr std::size_t kParticles = 41;
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::uniform_int_distribution<std::uint32_t> pick(0, kParticles - 1);
  std::vector<Vec3Padded> x(kParticles);
  for (auto& p : x) p.v = Vec3{val(gen), val(gen), val(gen)};
  std::vector<Vec3Padded> y(kParticles);
  for (auto& p : y) p.v = Vec3{val(gen), val(gen), val(gen)};
  for (std::uint32_t n = 0; n < 20; ++n) {
    // A row inside a longer list: entries [3, 3 + n).
    std::vector<std::uint32_t> idx(n + 6);
    std::vector<float> c(n + 6);
    for (auto& j : idx) j = pick(gen);
    for (auto& w : c) w = static_cast<float>(val(gen));
    Vec3 direct;
    double scale = 0;
    for (std::uint32_t k = 3; k < 3 + n; ++k) {
      direct += double{c[k]} * x[idx[k]].v;
      scale += std::abs(double{c[k]}) * norm(x[idx[k]].v);
    }
    const Vec3 s = detail::padded_row_sum(c.data(), idx.data(), 3, 3 + n, x.data());
    // The four partial sums reorder the additions: equal to rounding.
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(s[a], direct[a], 1e-15 * (1 + scale)) << "n " << n << " axis " << a;
    // Two vectors in one walk: each sum exactly as padded_row_sum() adds it up.
    Vec3 sx, sy;
    detail::padded_row_sum2(c.data(), idx.data(), 3, 3 + n, x.data(), y.data(), sx, sy);
    const Vec3 ty = detail::padded_row_sum(c.data(), idx.data(), 3, 3 + n, y.data());
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(sx[a], s[a]) << "n " << n << " axis " << a;
      EXPECT_EQ(sy[a], ty[a]) << "n " << n << " axis " << a;
    }
  }
}

}  // namespace
}  // namespace snowsph
