// Neighbour search against brute force: random sets, degenerate sets (one cell, points on cell faces, empty),
// periodic wrap, and independence of the thread count.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <random>

#include "point_sets.hpp"
#include "snowsph/neighbor_search.hpp"

using namespace snowsph;

namespace {

std::vector<std::vector<std::uint32_t>> brute_force(const std::vector<Vec3>& p, double r, const NeighborhoodSearch& ns) {
  std::vector<std::vector<std::uint32_t>> out(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (i == j) continue;
      const Vec3 d = ns.displacement(p[i], p[j]);
      if (dot(d, d) < r * r) out[i].push_back(static_cast<std::uint32_t>(j));
    }
  return out;
}

void expect_same(const std::vector<Vec3>& p, double r, const Box& box, std::array<bool, 3> per, int dim, int threads) {
  NeighborhoodSearch ns(r, box, per, dim);
  ns.update(p);
  NeighborList nl;
  ns.find_neighbors(p, nl, threads);
  const auto ref = brute_force(p, r, ns);
  ASSERT_EQ(nl.offset.size(), p.size() + 1);
  std::size_t total = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::vector<std::uint32_t> got(nl.index.begin() + nl.offset[i], nl.index.begin() + nl.offset[i + 1]);
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, ref[i]) << "point " << i;
    total += got.size();
  }
  EXPECT_EQ(total, nl.total());
}

// Every point's list, sorted, against brute force less the pairs of two passive points.
void expect_brute_force_without_passive_pairs(const std::vector<Vec3>& p, double r, const NeighborhoodSearch& ns,
                                              const std::vector<std::uint8_t>& passive, const NeighborList& nl) {
  const auto ref = brute_force(p, r, ns);
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::vector<std::uint32_t> want;
    for (auto j : ref[i]) if (!(passive[i] && passive[j])) want.push_back(j);
    std::vector<std::uint32_t> got(nl.index.begin() + nl.offset[i], nl.index.begin() + nl.offset[i + 1]);
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, want) << "point " << i;
  }
}

using test::random_points;

}  // namespace

TEST(NeighborSearch, RandomMatchesBruteForce) {
  const Box box{{0, 0, 0}, {1, 0.7, 0.5}};
  for (int dim : {2, 3})
    for (unsigned seed : {1u, 2u, 3u}) expect_same(random_points(dim == 2 ? 1500 : 2500, box, dim, seed), 0.07, box, {false, false, false}, dim, 2);
}

TEST(NeighborSearch, PeriodicWrapMatchesBruteForce) {
  const Box box{{-0.5, 0, 0}, {0.5, 1, 0.4}};
  for (int dim : {2, 3}) {
    auto p = random_points(1200, box, dim, 7);
    expect_same(p, 0.1, box, {true, false, false}, dim, 2);
    expect_same(p, 0.1, box, {true, true, dim == 3}, dim, 1);
  }
}

// The float scan decides most pairs alone; only hits in the thin shell around the radius (its rounding
// margin, ~1e-6 m here) get the exact double test. Pairs placed at the radius plus or minus a little less than
// the margin must come out as brute force says: in when closer, out when at or beyond it.
TEST(NeighborSearch, PairsAtTheRadiusAreDecidedExactly) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const double r = 0.1;
  std::vector<Vec3> p;
  const double offsets[] = {-3e-7, -3e-8, -3e-9, 0.0, 3e-9, 3e-8, 3e-7, -2e-6, 2e-6};
  double y = 0.05;
  for (const double e : offsets) {
    for (const Vec3 dir : {Vec3{1, 0, 0}, Vec3{0.6, 0.8, 0}, Vec3{0.48, 0.6, 0.64}}) {
      const Vec3 a{0.37, y, 0.41};
      p.push_back(a);
      p.push_back(a + (r + e) * dir);
      y += 0.29;
      if (y > 0.8) y -= 0.73;
    }
  }
  expect_same(p, r, box, {false, false, false}, 3, 1);
  expect_same(p, r, box, {false, false, false}, 3, 2);
  // The offsets straddle the radius: some pairs are in and some out, so the test can tell.
  NeighborhoodSearch ns(r, box, {false, false, false}, 3);
  ns.update(p);
  NeighborList nl;
  ns.find_neighbors(p, nl, 1);
  const auto ref = brute_force(p, r, ns);
  std::size_t in = 0;
  for (std::size_t i = 0; i < p.size(); i += 2) in += std::count(ref[i].begin(), ref[i].end(), i + 1);
  EXPECT_GT(in, 0u);
  EXPECT_LT(in, p.size() / 2);
}

// mark_reachable() flags cells with a value new to each call, not by clearing the grid: every call must see
// only its own sources, also after the value wraps (255 calls).
TEST(NeighborSearch, ReachableMarksForgetEarlierCalls) {
  const Box box{{0, 0, 0}, {1, 0.7, 0.5}};
  const double r = 0.06;
  const auto p = random_points(2000, box, 3, 11);
  std::vector<std::uint8_t> left(p.size()), right(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    left[i] = p[i].x < 0.2;
    right[i] = p[i].x > 0.8;
  }
  NeighborhoodSearch reused(r, box, {false, false, false}, 3);
  std::vector<std::uint8_t> want_left, want_right, got;
  NeighborhoodSearch(r, box, {false, false, false}, 3).mark_reachable(p, left, want_left);
  NeighborhoodSearch(r, box, {false, false, false}, 3).mark_reachable(p, right, want_right);
  ASSERT_NE(want_left, want_right);
  for (int call = 0; call < 600; ++call) {
    const bool l = call % 3 != 0;
    reused.mark_reachable(p, l ? left : right, got, 1 + call % 2);
    ASSERT_EQ(got, l ? want_left : want_right) << "call " << call;
  }
}

TEST(NeighborSearch, AllInOneCell) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  auto p = random_points(200, Box{{0.5, 0.5, 0.5}, {0.52, 0.52, 0.52}}, 3, 4);
  p.push_back({0.51, 0.51, 0.51});
  p.push_back({0.51, 0.51, 0.51});  // two coincident points are neighbours of each other
  expect_same(p, 0.1, box, {false, false, false}, 3, 2);
}

TEST(NeighborSearch, PointsOnCellFacesAndOutsideDomain) {
  // A lattice whose spacing equals the cell size puts every point on a cell face; pairs at exactly the radius
  // are not neighbours (strict <), pairs just inside are.
  const Box box{{0, 0, 0}, {1, 1, 1}};
  std::vector<Vec3> p;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 10; ++j) p.push_back({i * 0.1, j * 0.1, 0.0});
  p.push_back({1.3, 0.5, 0.0});   // outside the grid: binned into an edge cell, still found
  p.push_back({1.35, 0.5, 0.0});
  p.push_back({-0.2, -0.2, 0.0});
  expect_same(p, 0.1, box, {false, false, false}, 2, 2);
  expect_same(p, 0.1000001, box, {false, false, false}, 2, 2);
}

TEST(NeighborSearch, Empty) {
  NeighborhoodSearch ns(0.1, {{0, 0, 0}, {1, 1, 1}}, {false, false, false}, 3);
  std::vector<Vec3> p;
  ns.update(p);
  NeighborList nl;
  ns.find_neighbors(p, nl, 2);
  EXPECT_EQ(nl.offset.size(), 1u);
  EXPECT_EQ(nl.total(), 0u);
}

TEST(NeighborSearch, SameListForAnyThreadCount) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(3000, box, 3, 11);
  NeighborhoodSearch ns(0.08, box, {false, false, false}, 3);
  ns.update(p);
  NeighborList a, b;
  ns.find_neighbors(p, a, 1);
  ns.find_neighbors(p, b, 2);
  EXPECT_EQ(a.offset, b.offset);
  EXPECT_EQ(a.index, b.index);
  // Binning on 2 and 3 threads (update()'s blocked scan over the cells) gives the same cell order and list.
  const auto order = ns.cell_order();
  const std::size_t fullest = ns.max_cell_count();
  for (int threads : {2, 3}) {
    ns.update(p, nullptr, threads);
    EXPECT_EQ(ns.cell_order(), order) << threads << " threads";
    EXPECT_EQ(ns.max_cell_count(), fullest);
    NeighborList c;
    ns.find_neighbors(p, c, threads);
    EXPECT_EQ(c.index, a.index);
  }
  EXPECT_GT(fullest, 0u);
}

TEST(NeighborSearch, CellOrderIsAPermutationGroupingCells) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(500, box, 3, 5);
  NeighborhoodSearch ns(0.2, box, {false, false, false}, 3);
  ns.update(p);
  auto order = ns.cell_order();
  std::sort(order.begin(), order.end());
  for (std::uint32_t k = 0; k < order.size(); ++k) ASSERT_EQ(order[k], k);
}

TEST(NeighborSearch, PassivePairsSkipped) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(400, box, 3, 9);
  std::vector<std::uint8_t> passive(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) passive[i] = i % 2;
  NeighborhoodSearch ns(0.15, box, {false, false, false}, 3);
  ns.update(p);
  NeighborList nl;
  ns.find_neighbors(p, nl, 2, nullptr, &passive);
  expect_brute_force_without_passive_pairs(p, 0.15, ns, passive, nl);
  for (std::size_t i = 0; i < p.size(); ++i) {
    // Active partners first, up to split (the implicit solve's products read only those).
    ASSERT_GE(nl.split[i], nl.offset[i]);
    ASSERT_LE(nl.split[i], nl.offset[i + 1]);
    for (std::uint32_t k = nl.offset[i]; k < nl.offset[i + 1]; ++k)
      EXPECT_EQ(passive[nl.index[k]] != 0, k >= nl.split[i]) << "point " << i << ", entry " << k - nl.offset[i];
  }
  NeighborList one;  // and the same list, split included, on one thread
  ns.find_neighbors(p, one, 1, nullptr, &passive);
  EXPECT_EQ(one.index, nl.index);
  EXPECT_EQ(one.split, nl.split);
}

// The passive points' lists are the transpose of the searched rows; two threads build it from the two ends
// (each list filled from its start and from its end). Many chunks of rows, passive points in runs as the
// walls are (the last 1,100 all passive, as a simulation numbers its walls after the fluid: the rows walked
// stop before them), on 1, 2 and 3 threads: the same list, each passive point's partners in point order.
TEST(NeighborSearch, PassiveListsInPointOrderOnAnyThreadCount) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(6000, box, 3, 21);
  std::vector<std::uint8_t> passive(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) passive[i] = (i / 700) % 2 || i >= 4900;
  NeighborhoodSearch ns(0.07, box, {false, false, false}, 3);
  ns.update(p);
  NeighborList two;
  ns.find_neighbors(p, two, 2, nullptr, &passive);
  expect_brute_force_without_passive_pairs(p, 0.07, ns, passive, two);
  std::size_t passive_entries = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!passive[i]) continue;
    passive_entries += two.count(i);
    for (std::uint32_t k = two.offset[i] + 1; k < two.offset[i + 1]; ++k)
      ASSERT_LT(two.index[k - 1], two.index[k]) << "passive point " << i;
  }
  EXPECT_GT(passive_entries, 10000u);
  for (int threads : {1, 3}) {
    NeighborList other;
    ns.find_neighbors(p, other, threads, nullptr, &passive);
    EXPECT_EQ(other.offset, two.offset) << threads << " threads";
    EXPECT_EQ(other.index, two.index) << threads << " threads";
    EXPECT_EQ(other.split, two.split) << threads << " threads";
  }
}

// A build whose team is smaller than the threads asked for (here a nested region: a team of one; also
// OMP_DYNAMIC) after a full-team build on the same search: the walls' lists must not take the earlier
// build's per-thread counts (they did: 91,183 entries instead of 71,138 in one reviewer's experiment, the
// extra ones stale indices).
TEST(NeighborSearch, ASmallerTeamThanAskedGivesTheSameList) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(6000, box, 3, 21);
  std::vector<std::uint8_t> passive(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) passive[i] = i % 2;
  NeighborhoodSearch ns(0.07, box, {false, false, false}, 3);
  ns.update(p);
  NeighborList full;
  ns.find_neighbors(p, full, 2, nullptr, &passive);
  NeighborList small;
  const int nested = omp_get_max_active_levels();
  omp_set_max_active_levels(1);  // the inner region below gets one thread
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    ns.find_neighbors(p, small, 2, nullptr, &passive);
  }
  omp_set_max_active_levels(nested);
  EXPECT_EQ(small.offset, full.offset);
  EXPECT_EQ(small.index, full.index);
  EXPECT_EQ(small.split, full.split);
  expect_brute_force_without_passive_pairs(p, 0.07, ns, passive, small);
}

// find_neighbors() keeps the first pass's hits for its second (within a budget of entries) and searches
// again only the rows beyond it: every budget must give the same list, split included, as searching twice.
TEST(NeighborSearch, KeptHitsGiveTheListOfASecondSearch) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  const auto p = random_points(3000, box, 3, 13);  // 12 chunks of 256 rows
  std::vector<std::uint8_t> passive(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) passive[i] = i % 3 == 0;
  NeighborhoodSearch ns(0.1, box, {false, false, false}, 3);
  ns.update(p);
  ns.set_keep_limit(0);  // every row searched twice
  NeighborList twice;
  ns.find_neighbors(p, twice, 2, nullptr, &passive);
  ASSERT_GT(twice.total(), 3000u);
  expect_brute_force_without_passive_pairs(p, 0.1, ns, passive, twice);
  // A third of the entries (some chunks kept, the rest searched again), all of them, and the default budget;
  // then the default again (the kept buffers reused).
  for (const std::size_t limit : {twice.total() / 3, twice.total(), NeighborhoodSearch::kKeepEntries,
                                  NeighborhoodSearch::kKeepEntries}) {
    ns.set_keep_limit(limit);
    for (int threads : {1, 2}) {
      NeighborList nl;
      ns.find_neighbors(p, nl, threads, nullptr, &passive);
      EXPECT_EQ(nl.offset, twice.offset) << limit << " entries kept, " << threads << " threads";
      EXPECT_EQ(nl.index, twice.index) << limit << " entries kept, " << threads << " threads";
      EXPECT_EQ(nl.split, twice.split) << limit << " entries kept, " << threads << " threads";
    }
  }
  // Without passive points too.
  NeighborList plain_twice, plain;
  ns.set_keep_limit(0);
  ns.find_neighbors(p, plain_twice, 2);
  ns.set_keep_limit(NeighborhoodSearch::kKeepEntries);
  ns.find_neighbors(p, plain, 2);
  EXPECT_EQ(plain.index, plain_twice.index);
  EXPECT_EQ(plain.offset, plain_twice.offset);
}

// A domain of 4096^3 search radii (each axis at its cap, 6.9e10 cells together) used to throw "neighbour grid
// too large" when the simulation was built, after the scene's checks had passed. Its grid now takes coarser
// cells (still no smaller than the radius) and finds the same pairs: two clusters of points far apart.
TEST(NeighborSearch, HugeSparseDomainTakesCoarserCells) {
  const double r = 0.05;
  const Box box{{0, 0, 0}, {4096 * r, 4096 * r, 4096 * r}};
  NeighborhoodSearch probe(r, box, {false, false, false}, 3);
  const auto n = probe.cells();
  EXPECT_LE(std::size_t(n[0]) * n[1] * n[2], std::size_t{1} << 27);
  for (int a = 0; a < 3; ++a) EXPECT_LE(r, box.max[a] / n[a]) << "axis " << a;  // cells no smaller than r
  auto p = random_points(800, Box{{0, 0, 0}, {0.5, 0.5, 0.5}}, 3, 11);
  const auto q = random_points(800, Box{{200, 200, 200}, {200.5, 200.5, 200.5}}, 3, 12);
  p.insert(p.end(), q.begin(), q.end());
  expect_same(p, r, box, {false, false, false}, 3, 2);
}

TEST(NeighborSearch, RejectsTooShortPeriodicAxis) {
  EXPECT_THROW(NeighborhoodSearch(0.4, {{0, 0, 0}, {1, 1, 1}}, {true, false, false}, 3), std::invalid_argument);
}

// Boundary skipping relies on two things: a point that a source can reach (within the radius) is always
// marked, and binning only the marked points leaves every source's list exactly as with all points binned
// (the points left out had no source within the radius); passive points left out get empty lists.
TEST(NeighborSearch, ReachableMarksAndPartialBinningMatchBruteForce) {
  const Box box{{0, 0, 0}, {1, 0.7, 0.5}};
  const double r = 0.06;
  for (int dim : {2, 3}) {
    const auto p = random_points(dim == 2 ? 1500 : 3000, box, dim, 7);
    std::vector<std::uint8_t> source(p.size(), 0), passive(p.size(), 0);
    // Sources in a blob, passive points elsewhere: the flume's situation.
    for (std::size_t i = 0; i < p.size(); ++i) {
      source[i] = p[i].x < 0.3 && p[i].y < 0.3;
      passive[i] = !source[i];
    }
    for (std::array<bool, 3> per : {std::array<bool, 3>{false, false, false}, std::array<bool, 3>{true, false, false}}) {
      NeighborhoodSearch ns(r, box, per, dim);
      std::vector<std::uint8_t> mark;
      ns.mark_reachable(p, source, mark);
      const auto ref = brute_force(p, r, ns);
      std::size_t marked = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        marked += mark[i];
        if (source[i]) { EXPECT_TRUE(mark[i]); continue; }
        const bool near = std::any_of(ref[i].begin(), ref[i].end(), [&](std::uint32_t j) { return source[j] != 0; });
        if (near) { EXPECT_TRUE(mark[i]) << "point " << i << " is within reach of a source but not marked"; }
      }
      EXPECT_LT(marked, p.size());  // something was left out
      NeighborList all, part;
      ns.update(p);
      ns.find_neighbors(p, all, 2, nullptr, &passive);
      ns.update(p, &mark);
      ns.find_neighbors(p, part, 2, nullptr, &passive);
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (!mark[i]) { EXPECT_EQ(part.count(i), 0u); continue; }
        ASSERT_EQ(part.count(i), all.count(i)) << "point " << i;
        for (std::size_t k = 0; k < part.count(i); ++k)
          EXPECT_EQ(part.index[part.offset[i] + k], all.index[all.offset[i] + k]);  // same order, too
      }
    }
  }
}

// The Verlet-skin rule (verlet_list_holds): fixed points below z = 0.1 (the walls, passive and binned only
// where a moving point can reach them, as the simulation does), moving points above. Each displacement field
// the rule accepts must leave every pair now closer than r in the list built at the start; two it rejects
// (halves colliding, the fluid sunk into the bed) show that the check does find missing pairs.
TEST(NeighborSearch, VerletRuleKeepsEveryPairWithinTheRadius) {
  const Box box{{0, 0, 0}, {1, 0.7, 0.5}};
  const double r = 0.06, skin = 0.2 * r;
  const auto p = random_points(6000, box, 3, 11);
  std::vector<std::uint8_t> moving(p.size()), passive(p.size()), mark;
  for (std::size_t i = 0; i < p.size(); ++i) { moving[i] = p[i].z >= 0.1; passive[i] = !moving[i]; }
  NeighborhoodSearch ns(r + skin, box, {false, false, false}, 3);
  ns.mark_reachable(p, moving, mark);
  ns.update(p, &mark);
  NeighborList nl;
  ns.find_neighbors(p, nl, 2, nullptr, &passive);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  const auto unit = [&] { Vec3 d{g(rng), g(rng), g(rng)}; return d * (1.0 / std::sqrt(dot(d, d))); };
  // Returns the pairs with a moving point now closer than r that the list lacks; sets `holds` by the rule.
  const auto missing = [&](const auto& field, bool& holds) {
    std::vector<Vec3> q = p;
    double dmax2 = 0;
    Vec3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!moving[i]) continue;
      const Vec3 d = field(p[i]);
      q[i] = p[i] + d;
      dmax2 = std::max(dmax2, dot(d, d));
      for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], d[a]); hi[a] = std::max(hi[a], d[a]); }
    }
    holds = verlet_list_holds(dmax2, hi - lo, skin);
    std::size_t lacking = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < p.size(); ++j) {
        if (i == j || !(moving[i] || moving[j]) || dot(q[i] - q[j], q[i] - q[j]) >= r * r) continue;
        const auto b = nl.index.begin() + nl.offset[i], e = nl.index.begin() + nl.offset[i + 1];
        lacking += std::find(b, e, static_cast<std::uint32_t>(j)) == e;
      }
    return lacking;
  };
  const Vec3 along{0.8, 0.0, -0.6};  // down a slope, unit
  bool holds = false;
  // Sliding together by almost the skin (twice the plain rule's reach), with a little jitter each.
  EXPECT_EQ(missing([&](const Vec3&) { return along * (0.97 * skin) + unit() * (0.01 * skin); }, holds), 0u);
  EXPECT_TRUE(holds);
  // Shear over the bed: from 0 at the bed to 0.9 skin at the top.
  EXPECT_EQ(missing([&](const Vec3& x) { return along * (0.9 * skin * (x.z - 0.1) / 0.4); }, holds), 0u);
  EXPECT_TRUE(holds);
  // Random directions at the plain rule's limit: the new rule need not accept it; if it does, nothing lacks.
  const std::size_t random_lacking = missing([&](const Vec3&) { return unit() * (0.49 * skin); }, holds);
  if (holds) { EXPECT_EQ(random_lacking, 0u); }
  // Two halves colliding head-on, each by 0.9 skin (each within the skin, but pairs close in by 1.8 skins):
  // rejected, and pairs are indeed missing.
  EXPECT_GT(missing([&](const Vec3& x) { return Vec3{x.x < 0.5 ? 0.9 * skin : -0.9 * skin, 0, 0}; }, holds), 0u);
  EXPECT_FALSE(holds);
  // Into the bed by 1.5 skins: rejected, and pairs with the walls are indeed missing.
  EXPECT_GT(missing([&](const Vec3&) { return Vec3{0, 0, -1.5 * skin}; }, holds), 0u);
  EXPECT_FALSE(holds);
}
