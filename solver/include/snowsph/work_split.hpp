// Contiguous per-thread blocks of the loops over particles, sized by each thread's measured speed.
//
// Why: on the project's VM one of the two vCPUs is at times about 1.5 times slower than the other on the
// rate pass, for minutes, while the FMA chains run at full speed on both (docs/performance-log.md, session
// 19: the slowness follows the vCPU when the threads are pinned, not the rows). With equal blocks the fast
// thread then waits for a fifth to a third of every pass. Dynamic chunks would balance the load but
// interleave the rows of the two threads, and a row's partners are mostly its neighbours in the cell order,
// whose records the same thread wrote in the loop before (session 18: contiguous blocks 8-16 % faster than
// chunks of 256 rows). So the blocks stay contiguous, and their cuts move: after each measured loop, each
// thread's share becomes proportional to its speed on it, half-way from the old share (one measurement is
// noisy), and no share falls below a quarter of an equal one.
//
// The split decides only which thread computes a row, never the order of a sum, so results do not depend
// on it (the loops that use it reduce by maximum or minimum only).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace snowsph {

class WorkSplit {
 public:
  // Equal shares for `threads` threads.
  explicit WorkSplit(int threads = 1) {
    const int T = std::max(1, threads);
    cut_.resize(static_cast<std::size_t>(T) + 1);
    for (int t = 0; t <= T; ++t) cut_[static_cast<std::size_t>(t)] = static_cast<double>(t) / T;
  }
  int threads() const { return static_cast<int>(cut_.size()) - 1; }
  double share(int t) const { return cut_[static_cast<std::size_t>(t) + 1] - cut_[static_cast<std::size_t>(t)]; }

  // Thread t's block [begin, end) of [0, n) in a team of `team` threads; the blocks of t = 0 .. team-1 tile
  // [0, n) in order. A team of another size than the split's gets equal blocks.
  std::pair<std::size_t, std::size_t> block(std::size_t n, int t, int team) const {
    const auto at = [&](double c) { return static_cast<std::size_t>(std::llround(c * static_cast<double>(n))); };
    if (team != threads()) return {at(static_cast<double>(t) / team), at(static_cast<double>(t + 1) / team)};
    const std::size_t k = static_cast<std::size_t>(t);
    return {at(cut_[k]), at(cut_[k + 1])};  // (cut_[T] is exactly 1: the last block ends at n)
  }

  // busy_s[t]: the seconds thread t spent on its block of a loop split by block(). Moves the cuts towards
  // shares proportional to the threads' speeds (share / seconds). Times under a microsecond are not
  // measurements: the cuts stay.
  void rebalance(const double* busy_s) {
    const int T = threads();
    if (T < 2) return;
    std::vector<double>& s = scratch_;
    s.resize(static_cast<std::size_t>(T));
    double total = 0;
    for (int t = 0; t < T; ++t) {
      if (!(busy_s[t] > 1e-6)) return;
      s[static_cast<std::size_t>(t)] = share(t) / busy_s[t];
      total += s[static_cast<std::size_t>(t)];
    }
    // Half-way to the speeds' shares (these sum to 1), then the shares under the floor raised to it and the
    // others scaled down to make room, until none is under it (at most T rounds).
    for (int t = 0; t < T; ++t) s[static_cast<std::size_t>(t)] = 0.5 * (share(t) + s[static_cast<std::size_t>(t)] / total);
    const double floor = 0.25 / T;
    for (int round = 0; round < T; ++round) {
      double raised = 0, rest = 0;
      for (const double x : s) {
        if (x <= floor) raised += floor;
        else rest += x;
      }
      if (rest <= 0) break;
      bool under = false;
      for (double& x : s) {
        if (x <= floor) x = floor;
        else if ((x *= (1.0 - raised) / rest) < floor) under = true;
      }
      if (!under) break;
    }
    for (int t = 0; t < T; ++t) cut_[static_cast<std::size_t>(t) + 1] = cut_[static_cast<std::size_t>(t)] + s[static_cast<std::size_t>(t)];
    cut_.back() = 1.0;
  }

 private:
  std::vector<double> cut_;      // T + 1 cumulative shares: cut_[0] = 0, cut_[T] = 1
  std::vector<double> scratch_;  // rebalance()'s speeds (kept: no allocation per call)
};

}  // namespace snowsph
