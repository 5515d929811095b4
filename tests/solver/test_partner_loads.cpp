// The partner loaders of snowsph/partner_loads.hpp against the direct loops they replace: every row length
// around the vector widths (0 to 39 entries for the records, 0 to 19 for the sums and the solve's assembly),
// partners in any order and repeated, records at any index.
#include <gtest/gtest.h>

#include <cmath>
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
  }
}

// The implicit solve's row assembly: each coefficient is the formula's, rounded to float, with mu_j from the
// partner's 4th slot for a positive weight and mu_i otherwise; the sum is of the rounded coefficients; the
// vector sums are padded_row_sum()'s with those coefficients, to the last bit, for every split of the row into
// active and passive entries.
TEST(PartnerLoads, AssemblyRowGivesTheCoefficientsAndTheirSums) {
  constexpr std::size_t kParticles = 41;
  std::mt19937 gen(13);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::uniform_real_distribution<double> visc(0.5, 50.0);
  std::uniform_int_distribution<std::uint32_t> pick(0, kParticles - 1);
  std::vector<Vec3Padded> x(kParticles), y(kParticles);
  for (auto& p : x) p = Vec3Padded{Vec3{val(gen), val(gen), val(gen)}, visc(gen)};  // pad: mu_j
  for (auto& p : y) p.v = Vec3{val(gen), val(gen), val(gen)};
  const double dt = 1e-4, mu_i = 7.25;
  for (std::uint32_t n = 0; n < 20; ++n)
    for (std::uint32_t active = 0; active <= n; active += (n > 8 ? 3 : 1)) {
      // Entries [3, 3 + n) of a longer list, the first `active` of them active; weights of both signs and 0.
      std::vector<std::uint32_t> idx(n + 6);
      std::vector<float> w(n + 6);
      for (auto& j : idx) j = pick(gen);
      for (std::size_t k = 0; k < w.size(); ++k) w[k] = k % 7 == 5 ? 0.0f : static_cast<float>(val(gen));
      const std::uint32_t k0 = 3, ka = 3 + active, k1 = 3 + n;
      std::vector<float> c(n + 6, -1.0f), c2(n + 6, -1.0f);
      Vec3 sx, sy, sx1, unused;
      const double d = detail::padded_assembly_row<true>(w.data(), idx.data(), k0, ka, k1, dt, mu_i, x.data(),
                                                         y.data(), c.data(), sx, sy);
      const double d1 = detail::padded_assembly_row<false>(w.data(), idx.data(), k0, ka, k1, dt, mu_i, x.data(),
                                                           nullptr, c2.data(), sx1, unused);
      double sum = 0, scale = 0;
      for (std::uint32_t k = 0; k < w.size(); ++k) {
        if (k < k0 || k >= k1) {  // (outside the row: not written)
          EXPECT_EQ(c[k], -1.0f);
          continue;
        }
        const double mu_j = k < ka && w[k] > 0 ? x[idx[k]].pad : mu_i;
        const float expect = static_cast<float>(dt * (mu_i + mu_j) * std::abs(double{w[k]}));
        ASSERT_EQ(c[k], expect) << "n " << n << " active " << active << " k " << k;
        ASSERT_EQ(c2[k], expect);
        sum += c[k];
        scale += std::abs(c[k]);
      }
      EXPECT_NEAR(d, sum, 1e-15 * scale) << "n " << n << " active " << active;
      EXPECT_EQ(d1, d);
      const Vec3 tx = detail::padded_row_sum(c.data(), idx.data(), k0, ka, x.data());
      const Vec3 ty = detail::padded_row_sum(c.data(), idx.data(), k0, ka, y.data());
      for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(sx[a], tx[a]) << "n " << n << " active " << active << " axis " << a;
        EXPECT_EQ(sy[a], ty[a]) << "n " << n << " active " << active << " axis " << a;
        EXPECT_EQ(sx1[a], tx[a]);
      }
    }
}

}  // namespace
}  // namespace snowsph
