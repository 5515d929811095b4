// The partner loaders of snowsph/partner_loads.hpp against the direct loops they replace: every row length
// around the vector widths (0 to 39 entries for the records, 0 to 19 for the sums and the solve's assembly),
// partners in any order and repeated, records at any index; and the rate pass's lane helpers (lanes16.hpp)
// against the scalar operations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "snowsph/lanes16.hpp"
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
    // A row of n entries and the 16 after it (what a row's last block reads past its end).
    std::vector<std::uint32_t> idx(n + 16);
    for (auto& j : idx) j = pick(gen);
    for (std::size_t q = 0; q < n; q += 16) {
      std::vector<detail::Record> out(16);  // 16 fields of 16 floats, 64-byte aligned
      float* o = out.data()->v;
      detail::gather_record_block(rec.data(), idx.data() + q, o);
      for (std::size_t l = 0; l < 16; ++l)
        for (std::size_t c = 0; c < detail::kRecord; ++c)
          ASSERT_EQ(o[16 * c + l], rec[idx[q + l]].v[c]) << "n " << n << " q " << q << " l " << l << " c " << c;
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

// lanes16.hpp: the sums of many vectors' lanes at once are each vector's sum, by one tree for all.
template <std::size_t N>
void check_lane_sums(std::mt19937& gen) {
  std::uniform_real_distribution<float> val(-1.0f, 1.0f);
  lanes::F16 s[N];
  for (auto& v : s)
    for (std::size_t l = 0; l < lanes::kLanes; ++l) v[l] = val(gen);
  float out[N];
  lanes::lane_sums(s, out);
  for (std::size_t n = 0; n < N; ++n) {
    double direct = 0, scale = 0;
    for (std::size_t l = 0; l < lanes::kLanes; ++l) { direct += s[n][l]; scale += std::abs(s[n][l]); }
    EXPECT_NEAR(out[n], direct, 16 * 6e-8 * scale) << "N " << N << " sum " << n;
    EXPECT_EQ(out[n], lanes::lane_sum(s[n])) << "N " << N << " sum " << n;  // the same tree, to the bit
  }
}

TEST(Lanes16, LaneSumsAreEachVectorsSum) {
  std::mt19937 gen(3);
  for (int rep = 0; rep < 20; ++rep) {
    check_lane_sums<1>(gen);
    check_lane_sums<5>(gen);
    check_lane_sums<14>(gen);
    check_lane_sums<16>(gen);
  }
  // Lane l of one vector alone: the sum is the lane itself, so no lane is dropped or counted twice.
  for (std::size_t l = 0; l < lanes::kLanes; ++l) {
    lanes::F16 s[14] = {};
    s[13][l] = 1.0f;
    s[2][l] = 2.0f;
    float out[14];
    lanes::lane_sums(s, out);
    for (std::size_t n = 0; n < 14; ++n) EXPECT_EQ(out[n], n == 13 ? 1.0f : n == 2 ? 2.0f : 0.0f) << l << " " << n;
  }
}

TEST(Lanes16, LaneFunctionsAreTheScalarOnesLaneByLane) {
  alignas(64) float a[16], b[16];
  for (std::size_t l = 0; l < 16; ++l) {
    a[l] = 0.75f * static_cast<float>(l) - 5.5f;  // ties to even included: -5.5, -2.5, 0.5, ...
    b[l] = 3.0f - 0.5f * static_cast<float>(l);
  }
  const lanes::F16 A = lanes::load(a), B = lanes::load(b);
  const lanes::F16 mx = lanes::max(A, B), rn = lanes::nearbyint(A), sq = lanes::sqrt(A * A);
  for (std::size_t l = 0; l < 16; ++l) {
    EXPECT_EQ(mx[l], std::max(a[l], b[l])) << l;
    EXPECT_EQ(rn[l], std::nearbyint(a[l])) << l;
    EXPECT_EQ(sq[l], std::sqrt(a[l] * a[l])) << l;
  }
  // store_first() writes the first n lanes and nothing after them.
  for (std::size_t n = 0; n <= 16; ++n) {
    float out[20];
    std::fill(out, out + 20, -1.0f);
    lanes::store_first(out + 1, A, n);
    EXPECT_EQ(out[0], -1.0f);
    for (std::size_t l = 0; l < 19; ++l) EXPECT_EQ(out[l + 1], l < n ? a[l] : -1.0f) << "n " << n << " lane " << l;
  }
}

}  // namespace
}  // namespace snowsph
