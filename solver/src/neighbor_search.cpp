#include "snowsph/neighbor_search.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include <omp.h>

#include "row_scan.hpp"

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
    // (Clamped in double: len / radius can exceed any int, and the conversion would be undefined.)
    n_[a] = static_cast<int>(std::clamp(std::floor(len / radius), 1.0, double{1 << 12}));
    inv_cell_[a] = n_[a] / len;
    if (periodic[a]) {
      if (n_[a] < 3)
        throw std::invalid_argument("periodic axis " + std::to_string(a) + " must span at least 3 search radii");
      period_[a] = len;
    }
  }
  // A huge, sparse domain (each axis within its cap, all three together too many cells: 512 MiB of cell starts
  // at the cap) takes coarser cells on its finest axes until the grid fits. Before session 29 this threw, so
  // that a scene the checks accepted (a flume release far from the flume) failed when its run began.
  constexpr std::size_t kMaxCells = std::size_t{1} << 27;
  const auto cells = [&] { return static_cast<std::size_t>(n_[0]) * n_[1] * n_[2]; };
  while (cells() > kMaxCells) {
    int a = -1;  // the finest axis that can be halved (a periodic one keeps its 3 cells)
    for (int b = 0; b < dim; ++b)
      if (n_[b] > 1 && !(periodic[b] && n_[b] < 6) && (a < 0 || n_[b] > n_[a])) a = b;
    if (a < 0) throw std::invalid_argument("neighbour grid too large");  // (3 periodic axes of 5 cells: unreachable)
    n_[a] = (n_[a] + 1) / 2;
    inv_cell_[a] = n_[a] / (domain.max[a] - domain.min[a]);
  }
  const std::size_t ncells = cells();
  cell_count_ = ncells;
  cell_start_.assign(2, 0);  // no cell counted before the first update() (one spare: its counting sort fills in place)
}

void NeighborhoodSearch::update(const std::vector<Vec3>& points, const std::vector<std::uint8_t>* include,
                                int threads) {
  const std::size_t n = points.size();
  constexpr std::uint32_t kOut = 0xFFFFFFFFu;  // not binned
  point_cell_.resize(n);
  // Each point's cell (on the Kato flume most points are walls: a build bins ~10^5 of them), and the loops over
  // every cell (~3.6 10^6 on the flume at dx = 0.01 m, most of them empty: zeroing the counts, their prefix
  // sums) are shared among the threads; the per-point counting and placing stay serial (they would race),
  // one increment and one store per point. The sort fills in place, with no copy of the starts: point counts
  // go to cell_start_[c + 2], so that after the prefix sums cell_start_[c + 1] is the start of cell c;
  // placing a point advances it, and once all are placed cell_start_[c + 1] is the end of cell c, i.e. the
  // start of cell c + 1, and cell_start_[c] the start of cell c for every c (cell_start_[0] stays 0).
  const int nt = std::max(1, threads);
  // The box of the binned points' cells; whole along periodic axes, so that a row wraps within it.
  int lx = n_[0], ly = n_[1], lz = n_[2], hx = -1, hy = -1, hz = -1;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(min : lx, ly, lz) reduction(max : hx, hy, hz)
  for (std::size_t i = 0; i < n; ++i) {
    if (include && !(*include)[i]) continue;
    const auto c = cell_of(points[i]);
    lx = std::min(lx, c[0]); ly = std::min(ly, c[1]); lz = std::min(lz, c[2]);
    hx = std::max(hx, c[0]); hy = std::max(hy, c[1]); hz = std::max(hz, c[2]);
  }
  const int lo[3] = {lx, ly, lz}, hi[3] = {hx, hy, hz};
  for (int a = 0; a < 3; ++a) {
    const bool whole = period_[a] > 0 && hi[a] >= lo[a];
    box_lo_[a] = whole ? 0 : lo[a];
    box_n_[a] = whole ? n_[a] : std::max(0, hi[a] - lo[a] + 1);
  }
  const std::size_t nc = static_cast<std::size_t>(box_n_[0]) * box_n_[1] * box_n_[2];
  cell_start_.resize(nc + 2);
  block_sum_.assign(static_cast<std::size_t>(nt) + 1, 0);
  std::uint32_t max_count = 0;
#pragma omp parallel num_threads(nt) reduction(max : max_count)
  {
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n; ++i) {
      if (include && !(*include)[i]) { point_cell_[i] = kOut; continue; }
      const auto c = cell_of(points[i]);
      point_cell_[i] = static_cast<std::uint32_t>(box_cell(c[0], c[1], c[2]));
    }
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < nc + 2; ++c) cell_start_[c] = 0;
#pragma omp single
    for (std::size_t i = 0; i < n; ++i)
      if (point_cell_[i] != kOut) ++cell_start_[point_cell_[i] + 2];
    // Blocked scan of cell_start_[2 .. nc + 2): each thread sums its block, the block totals are added up,
    // each block adds its offset.
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
    const std::size_t b = 2 + nc * static_cast<std::size_t>(t) / team, e = 2 + nc * (t + 1ull) / team;
    std::uint32_t sum = 0;
    for (std::size_t c = b; c < e; ++c) {
      max_count = std::max(max_count, cell_start_[c]);
      sum += cell_start_[c];
      cell_start_[c] = sum;
    }
    block_sum_[static_cast<std::size_t>(t) + 1] = sum;
#pragma omp barrier
#pragma omp single
    for (int u = 1; u <= team; ++u) block_sum_[static_cast<std::size_t>(u)] += block_sum_[static_cast<std::size_t>(u) - 1];
    const std::uint32_t before = block_sum_[static_cast<std::size_t>(t)];
    for (std::size_t c = b; c < e; ++c) cell_start_[c] += before;
  }
  max_count_ = max_count;
  // Counting sort: stable, so points within a cell keep their relative order (deterministic neighbour order).
  const std::size_t binned = cell_start_[nc + 1];
  sorted_.resize(binned);
  for (std::size_t i = 0; i < n; ++i)
    if (point_cell_[i] != kOut) sorted_[cell_start_[point_cell_[i] + 1]++] = static_cast<std::uint32_t>(i);
}

int NeighborhoodSearch::candidate_ranges(const Vec3& p, double reach, SlotRange* out) const {
  const auto c = cell_of(p);
  // Squared gaps from p to its cell's lower and upper faces, as in find_neighbors() (0: no skipping there).
  double lo2[3] = {0, 0, 0}, hi2[3] = {0, 0, 0};
  for (int a = 0; a < dim_; ++a) {
    if (period_[a] > 0 || c[a] == 0 || c[a] == n_[a] - 1) continue;
    const double frac = (p[a] - domain_.min[a]) * inv_cell_[a] - c[a];
    const double lo = frac / inv_cell_[a], hi = (1.0 - frac) / inv_cell_[a];
    lo2[a] = lo * lo;
    hi2[a] = hi * hi;
  }
  const double reach2 = reach * reach * (1.0 + 1e-9);
  int count = 0;
  const int dz = dim_ == 3 ? 1 : 0;
  auto add = [&](std::size_t first_cell, std::size_t last_cell) {  // cells first..last of one row
    const std::uint32_t b = cell_start_[first_cell], e = cell_start_[last_cell + 1];
    if (e > b) out[count++] = SlotRange{b, e};
  };
  for (int oz = -dz; oz <= dz; ++oz)
    for (int oy = -1; oy <= 1; ++oy) {
      int cy = c[1] + oy, cz = c[2] + oz;
      if (cy < 0 || cy >= n_[1]) {
        if (period_[1] > 0) cy = (cy + n_[1]) % n_[1];
        else continue;
      }
      if (cz < 0 || cz >= n_[2]) {
        if (period_[2] > 0) cz = (cz + n_[2]) % n_[2];
        else continue;
      }
      if (!in_box(1, cy) || !in_box(2, cz)) continue;  // (no binned point there)
      const double gap2 = (oy < 0 ? lo2[1] : oy > 0 ? hi2[1] : 0.0) + (oz < 0 ? lo2[2] : oz > 0 ? hi2[2] : 0.0);
      if (gap2 > reach2) continue;
      int x0 = c[0] - 1, x1 = c[0] + 1;
      if (gap2 + lo2[0] > reach2) x0 = c[0];
      if (gap2 + hi2[0] > reach2) x1 = c[0];
      if (period_[0] > 0 && (x0 < 0 || x1 >= n_[0])) {  // the row wraps: two ranges (n_[0] >= 3; the box is whole)
        if (x0 < 0) { add(box_cell(n_[0] - 1, cy, cz), box_cell(n_[0] - 1, cy, cz)); add(box_cell(0, cy, cz), box_cell(x1, cy, cz)); }
        else { add(box_cell(x0, cy, cz), box_cell(n_[0] - 1, cy, cz)); add(box_cell(0, cy, cz), box_cell(0, cy, cz)); }
        continue;
      }
      x0 = std::max(x0, box_lo_[0]);
      x1 = std::min(x1, box_lo_[0] + box_n_[0] - 1);
      if (x0 > x1) continue;
      add(box_cell(x0, cy, cz), box_cell(x1, cy, cz));
    }
  return count;
}

void NeighborhoodSearch::mark_reachable(const std::vector<Vec3>& points, const std::vector<std::uint8_t>& source,
                                        std::vector<std::uint8_t>& mark, int threads) const {
  const std::size_t n = points.size();
  // A cell is flagged when it holds this call's mark: no clearing of the ~10^6 cells each time, except once
  // every 255 calls, when the mark wraps.
  if (cell_flag_.size() != cell_count() || flag_mark_ == 255) {
    cell_flag_.assign(cell_count(), 0);
    flag_mark_ = 0;
  }
  const std::uint8_t flag = ++flag_mark_;
  // Flag the 3^dim block of cells around every source point: exactly the cells whose points a source can reach.
  // Threads flagging the same cell store the same value (relaxed atomic stores: plain byte stores here).
  // The sources come in cell order, mostly (the fluid is renumbered along the cells), so most of them share
  // the cell of the one before: a thread flags a cell's block once for a run of them.
  const int nt = std::max(1, threads);
#pragma omp parallel num_threads(nt)
  {
    std::size_t last = ~std::size_t{0};  // the cell this thread flagged around last (this call)
#pragma omp for schedule(dynamic, 2048)  // (the sources may all lie in one block)
    for (std::size_t i = 0; i < n; ++i) {
      if (!source[i]) continue;
      const auto c = cell_of(points[i]);
      const std::size_t cell = linear(c[0], c[1], c[2]);
      if (cell == last) continue;
      last = cell;
      for_each_cell_around(c, [&](std::size_t around) {
        std::atomic_ref<std::uint8_t>(cell_flag_[around]).store(flag, std::memory_order_relaxed);
      });
    }
  }
  mark.resize(n);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = cell_of(points[i]);
    mark[i] = source[i] || cell_flag_[linear(c[0], c[1], c[2])] == flag;
  }
}

void NeighborhoodSearch::find_neighbors(const std::vector<Vec3>& points, NeighborList& out, int threads,
                                        const std::vector<std::uint8_t>* wanted,
                                        const std::vector<std::uint8_t>* passive) const {
  const std::size_t n = points.size();
  out.offset.assign(n + 1, 0);
  const double r2 = radius_ * radius_;
  const int nt = std::max(1, threads);
  auto searched = [&](std::size_t i) { return (!wanted || (*wanted)[i]) && !(passive && (*passive)[i]); };
  // The candidates are found by the vectorised float test of row_scan.hpp over the binned points in slot
  // order (a copy made here, 13 B per point while the search runs), with the radius enlarged to cover its
  // rounding; each candidate is then tested exactly, in double precision, as before. Rows and a row's end
  // cells that lie wholly beyond the radius are not scanned (not on periodic axes or in edge cells).
  std::vector<float> xs, ys, zs;
  const double extent = detail::slot_positions(points, sorted_, domain_.min, xs, ys, zs, nt);
  const std::vector<std::uint8_t> none(sorted_.size() + 16, 0);  // no fluid flags: every candidate is wanted
  const double r_float = radius_ + detail::margin_for(extent);
  // Hits within the radius less the margin are within the radius in double too: only the thin shell between
  // the two (about 0.1 % of the hits on the Kato flume, by volume) is tested exactly.
  const double r_certain = std::max(0.0, radius_ - detail::margin_for(extent));
  detail::RowScan scan{xs.data(), ys.data(), zs.data(), none.data(), sorted_.data(),
                       static_cast<float>(r_float * r_float), {0, 0, 0}, {0, 0, 0},
                       static_cast<float>(r_certain * r_certain)};
  detail::set_periods(periods(), scan.period, scan.inv_period);
  const std::size_t capacity = 27 * max_cell_count() + 16;
  const bool periodic = any_periodic();
  // Writes every j != i within the radius of point i to buf, in a fixed order (rows of cells, then slots), and
  // returns their number. buf holds 2 capacity entries: the candidates, then their doubt flags.
  auto row_hits = [&](std::size_t i, std::uint32_t* buf) {
    SlotRange ranges[kMaxRanges];
    const int nr = candidate_ranges(points[i], radius_, ranges);
    const Vec3 p = points[i] - domain_.min;
    const float px = static_cast<float>(p.x), py = static_cast<float>(p.y), pz = static_cast<float>(p.z);
    const auto self = static_cast<std::uint32_t>(i);
    std::uint32_t* doubt = buf + capacity;
    const std::size_t m = periodic ? detail::scan_rows<true>(scan, ranges, nr, px, py, pz, self, false, buf, doubt)
                                   : detail::scan_rows<false>(scan, ranges, nr, px, py, pz, self, false, buf, doubt);
    std::size_t kept = 0;
    for (std::size_t k = 0; k < m; ++k) {
      if (doubt[k]) {
        const Vec3 d = displacement(points[i], points[buf[k]]);
        if (!(dot(d, d) < r2)) continue;
      }
      buf[kept++] = buf[k];
    }
    return kept;
  };
  // With passive points: a row's hits reordered in place, active partners first (each kind in search order),
  // and each passive partner counted in `counts` (when given); returns the active partners' number. Done once
  // per row, in the first pass, so that the second copies the row as it is. buf holds 2 capacity entries
  // (row_hits()): the passive partners wait in its second half.
  auto partition = [&](std::uint32_t* buf, std::size_t m, std::uint32_t* counts) {
    std::uint32_t* parked = buf + capacity;
    std::uint32_t n_active = 0, n_passive = 0;
    for (std::size_t k = 0; k < m; ++k) {  // (branch-free: j goes to both places, one advances)
      const std::uint32_t j = buf[k];
      const std::uint32_t is_passive = (*passive)[j] != 0;
      if (counts) counts[j] += is_passive;
      buf[n_active] = j;  // (n_active <= k: nothing unread is overwritten)
      parked[n_passive] = j;
      n_active += 1 - is_passive;
      n_passive += is_passive;
    }
    std::copy(parked, parked + n_passive, buf + n_active);
    return n_active;
  };
  // Two passes over the searched points, counting (and ordering each row) and then writing each list in its
  // place, so the list is built in `out` (no second copy of a large list: the list is most of a simulation's
  // memory). The first pass also keeps the hits of whole chunks of rows while keep_limit_ lasts, and the
  // second copies those instead of searching again: on the Kato flume (1.8 10^6 entries) every row is kept,
  // and a build searches once; at 10^6 particles most rows are searched twice, for 16 MiB.
  // Passive points are not searched (scanning 3^dim cells for each of many wall particles would cost more
  // than all the fluid); their lists are the transpose of the searched points' passive neighbours.
  std::vector<std::uint32_t>& fill = scratch_b_;  // passive points: list length, then next free slot
  fill.resize(passive ? n : 0);
  // Each thread counts its rows' passive partners in a counter array of its own, added up after the pass
  // (no atomic increment per passive partner).
  std::vector<std::uint32_t>& fill_t = scratch_c_;
  fill_t.resize(passive ? n * static_cast<std::size_t>(nt) : 0);
  // With passive points, a searched point's active partners are written first (the implicit solve's products
  // read only those: a passive partner's unknown is 0); split[i] holds their count until the offsets are known.
  if (passive) out.split.assign(n, 0);
  else out.split.clear();
  constexpr std::size_t kChunk = 256;  // rows per scheduled chunk, and per kept block
  constexpr std::uint64_t kNotKept = ~std::uint64_t{0};
  // The rows walked: every searched point lies below row_end. In a simulation the walls (passive, not
  // searched) are numbered after the fluid, 93 % of the points on the Kato preview: the chunk loops below
  // took most of their claims (dynamic schedule, one shared counter: a cache line passed between the cores
  // each time) on chunks with nothing to search. (Words of eight flags first; any non-zero flag is passive.)
  std::size_t row_end = n;
  if (passive && !wanted) {
    const std::uint8_t* pf = passive->data();
    for (std::uint64_t w; row_end >= 8; row_end -= 8) {
      std::memcpy(&w, pf + row_end - 8, 8);
      if (w != 0x0101010101010101ull) break;
    }
    while (row_end > 0 && pf[row_end - 1]) --row_end;
  }
  const std::size_t chunks = (row_end + kChunk - 1) / kChunk;
  chunk_kept_.assign(chunks, kNotKept);  // where each chunk's hits begin in keep_
  if (keep_size_ != keep_limit_) {
    // Left uninitialised (new[] without a value): only the pages written become resident. One buffer shared
    // by the threads, each chunk placed where the last one ended, so that what is resident is the kept hits
    // (per-thread buffers each grew to whatever share the dynamic schedule once gave their thread).
    keep_.reset(keep_limit_ > 0 ? new std::uint32_t[keep_limit_] : nullptr);
    keep_size_ = keep_limit_;
  }
  std::atomic<std::size_t> keep_used{0};
  // The offsets' blocked scan: each thread's block total, then their prefix (uint64: checked against 32 bits).
  std::vector<std::uint64_t> block_end(static_cast<std::size_t>(nt) + 1, 0);
  bool overflow = false;       // (or the list's allocation failed: `failed`)
  std::exception_ptr failed;
  std::atomic<std::size_t> transposed{0};  // chunks of rows claimed by the two ends of the walls' transposition
  // One parallel region for the whole build (the first pass, the offsets, the second pass, the walls' lists):
  // on the Kato preview a build of 3,690 fluid rows costs about a millisecond, and each region opened on two
  // vCPUs about 3 us (docs/performance-log.md, session 23).
  // Each thread's candidate buffer, sized here: an allocation that failed inside the region would end the
  // process (an exception must not leave an OpenMP region), and the service runs many jobs in one.
  if (row_bufs_.size() < static_cast<std::size_t>(nt)) row_bufs_.resize(static_cast<std::size_t>(nt));
  for (auto& b : row_bufs_)
    if (b.size() < 2 * capacity) b.resize(2 * capacity);
#pragma omp parallel num_threads(nt)
  {
  const int t = omp_get_thread_num(), team = omp_get_num_threads();
  std::vector<std::uint32_t>& buf = row_bufs_[static_cast<std::size_t>(t)];
  std::vector<std::uint32_t> chunk_hits;  // this chunk's rows' hits, until the chunk has its place in keep_
  std::uint32_t* const my_fill = passive ? fill_t.data() + static_cast<std::size_t>(t) * n : nullptr;
  if (passive) std::fill(my_fill, my_fill + n, 0u);
#pragma omp for schedule(dynamic, 1)
  for (std::size_t ch = 0; ch < chunks; ++ch) {
    chunk_hits.clear();
    // (once the budget is spent, the later chunks are not collected only to be dropped)
    bool keeping = keep_size_ > 0 && keep_used.load(std::memory_order_relaxed) < keep_size_;
    for (std::size_t i = ch * kChunk; i < std::min(row_end, (ch + 1) * kChunk); ++i) {
      if (!searched(i)) continue;
      const std::size_t m = row_hits(i, buf.data());
      if (passive) out.split[i] = partition(buf.data(), m, my_fill);
      out.offset[i + 1] = static_cast<std::uint32_t>(m);
      if (keeping) try {
        chunk_hits.insert(chunk_hits.end(), buf.data(), buf.data() + m);
      } catch (const std::bad_alloc&) {  // (not kept: the chunk's rows are searched again in the second pass)
        keeping = false;
        std::vector<std::uint32_t>().swap(chunk_hits);
      }
    }
    if (!keeping) continue;
    if (chunk_hits.empty()) { chunk_kept_[ch] = 0; continue; }  // (no hits to copy: nothing to search again)
    const std::size_t at = keep_used.fetch_add(chunk_hits.size(), std::memory_order_relaxed);
    if (at + chunk_hits.size() <= keep_size_) {  // (else its rows are searched again)
      std::copy(chunk_hits.begin(), chunk_hits.end(), keep_.get() + at);
      chunk_kept_[ch] = at;
    }
  }
  // (after the loop's barrier: every row's length and every thread's passive counts are in)
  // The offsets, by a blocked scan of the list lengths: a searched point's is out.offset[i + 1] (the first
  // pass's count), a passive point's the threads' counts of it added up (kept in fill[i]).
  const auto lengths = [&](std::size_t i) {
    if (!(passive && (*passive)[i])) return out.offset[i + 1];
    std::uint32_t c = 0;
    // The team's rows only: a smaller team than nt (OMP_DYNAMIC, a nested call) leaves the other rows
    // holding an earlier build's counts, and those made walls' lists too long, with stale entries.
    for (int u = 0; u < team; ++u) c += fill_t[static_cast<std::size_t>(u) * n + i];
    return fill[i] = c;
  };
  const std::size_t b = n * static_cast<std::size_t>(t) / team, e = n * (static_cast<std::size_t>(t) + 1) / team;
  std::uint64_t sum = 0;
  for (std::size_t i = b; i < e; ++i) sum += lengths(i);
  block_end[static_cast<std::size_t>(t) + 1] = sum;
#pragma omp barrier
#pragma omp single
  {
    for (int u = 1; u <= team; ++u) block_end[static_cast<std::size_t>(u)] += block_end[static_cast<std::size_t>(u) - 1];
    if (block_end[static_cast<std::size_t>(team)] > 0xFFFFFFF0u) overflow = true;
    else try {  // (an exception must not leave the region: it is thrown after it)
      out.index.resize(block_end[static_cast<std::size_t>(team)]);
    } catch (...) {
      failed = std::current_exception();
      overflow = true;
    }
  }
  if (!overflow) {
    std::uint64_t at = block_end[static_cast<std::size_t>(t)];
    for (std::size_t i = b; i < e; ++i) {
      at += passive && (*passive)[i] ? fill[i] : out.offset[i + 1];  // (the length, read before it is overwritten)
      out.offset[i + 1] = static_cast<std::uint32_t>(at);
    }
  }
#pragma omp barrier
  if (!overflow) {
#pragma omp for schedule(dynamic, 1) nowait
  for (std::size_t ch = 0; ch < chunks; ++ch) {
    const std::uint64_t at = chunk_kept_[ch];
    const std::uint32_t* src = at == kNotKept ? nullptr : keep_.get() + at;
    for (std::size_t i = ch * kChunk; i < std::min(row_end, (ch + 1) * kChunk); ++i) {
      if (!searched(i)) continue;
      // The row's hits as the first pass left them (active partners first): its copy, or searched again.
      const std::uint32_t m = out.offset[i + 1] - out.offset[i];
      const std::uint32_t* hits = src;
      if (src) {
        src += m;
      } else {
        row_hits(i, buf.data());
        if (passive) partition(buf.data(), m, nullptr);
        hits = buf.data();
      }
      std::copy(hits, hits + m, out.index.data() + out.offset[i]);
      if (passive) out.split[i] += out.offset[i];
    }
  }
  }
  if (passive && !overflow) {
    // Each searched point goes into the lists of its passive neighbours in point order, so every list's
    // order is fixed whatever the thread count. Two threads share the work without counting: thread 0 takes
    // chunks of rows from the front and fills each list from its start, thread 1 takes them from the back,
    // in reverse, and fills each list from its end; the two meet where the lists are full. (Until session
    // 24 this was serial: two threads that each walked every row and wrote their half of the walls took twice
    // as long, session 16. Here each row is read once.) A third thread and more have nothing to do here.
    std::uint32_t* const front = fill.data();
    std::uint32_t* const back = nt > 1 ? fill_t.data() : nullptr;  // (the threads' counts are spent)
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!searched(i)) out.split[i] = out.offset[i + 1];  // (a passive point's list, filled below: all active)
      front[i] = out.offset[i];
      if (back) back[i] = out.offset[i + 1];
    }
    // (after the barrier: the second pass's rows and every list's two ends are in place)
    const auto& pas = *passive;
    std::uint32_t* const index = out.index.data();
    std::size_t mine = 0;  // chunks this thread has taken from its end
    const auto i32 = [](std::size_t i) { return static_cast<std::uint32_t>(i); };
    while (t < 2 && transposed.fetch_add(1, std::memory_order_relaxed) < chunks) {
      const std::size_t ch = t == 0 ? mine : chunks - 1 - mine;
      ++mine;
      const std::size_t r0 = ch * kChunk, r1 = std::min(row_end, (ch + 1) * kChunk);
      if (t == 0) {
        for (std::size_t i = r0; i < r1; ++i)
          if (!pas[i])
            for (std::uint32_t k = out.split[i]; k < out.offset[i + 1]; ++k) index[front[index[k]]++] = i32(i);
      } else {
        for (std::size_t i = r1; i-- > r0;)
          if (!pas[i])
            for (std::uint32_t k = out.split[i]; k < out.offset[i + 1]; ++k) index[--back[index[k]]] = i32(i);
      }
    }
  }
  }
  if (failed) std::rethrow_exception(failed);
  if (overflow) throw std::overflow_error("neighbour list exceeds 32-bit indexing");
}

}  // namespace snowsph
