// The implicit viscous solve's preconditioners (implicit_viscosity.hpp): incomplete Cholesky against Jacobi
// on one backward-Euler system, the factor's rebuild when the particles are renumbered, and a flowing run that
// crosses renumberings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "scene_fixture.hpp"
#include "snowsph/geometry.hpp"
#include "snowsph/implicit_viscosity.hpp"
#include "snowsph/simulation.hpp"

using namespace snowsph;

namespace {

// One system (I - dt A) v* = v on the Kato snow cube at dx = 0.02 m (3,375 snow particles on a no-slip floor),
// with mu spread over four decades (as mu_eq is between sheared and resting snow) and random velocities.
struct Problem {
  SolverConfig cfg;
  Particles P;
  NeighborhoodSearch search;
  CubicSplineKernel kernel;
  NeighborList nl;
  std::vector<double> mu, rho;
  std::vector<std::uint32_t> fluid;
  std::vector<Vec3> v;

  explicit Problem(const Scene& s)
      : cfg(s.solver),
        P(build_particles(s.solver, s.geometry)),
        search(2.0 * s.solver.h() * 1.1, s.solver.domain, s.solver.periodic, s.solver.dim),
        kernel(s.solver.h(), s.solver.dim) {
    std::uint64_t seed = 12345;
    auto uniform = [&seed] {  // deterministic LCG, [0, 1)
      seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(seed >> 11) / 9007199254740992.0;
    };
    const std::size_t n = P.size();
    mu.resize(n);
    rho.assign(n, cfg.rho0);
    v.assign(n, Vec3{});
    for (std::size_t i = 0; i < n; ++i) {
      mu[i] = std::pow(10.0, 4.0 * uniform());  // 1 .. 1e4 Pa s
      if (P.is_fluid(i)) v[i] = Vec3{uniform() - 0.5, uniform() - 0.5, uniform() - 0.5};
    }
    rebuild();
  }
  // Neighbour list and fluid indices for the current numbering.
  void rebuild() {
    std::vector<std::uint8_t> passive(P.size());
    fluid.clear();
    for (std::size_t i = 0; i < P.size(); ++i) {
      passive[i] = !P.is_fluid(i);
      if (P.is_fluid(i)) fluid.push_back(static_cast<std::uint32_t>(i));
    }
    search.update(P.x);
    search.find_neighbors(P.x, nl, 2, nullptr, &passive);
  }
  // Renumbers every particle (reversed order) and its data, as Simulation::reorder_by_cell does.
  void renumber() {
    auto rev = [](auto& a) { std::reverse(a.begin(), a.end()); };
    rev(P.x); rev(P.v); rev(P.rho); rev(P.mass); rev(P.kind); rev(P.id); rev(P.wall_normal); rev(P.wall_depth);
    rev(mu); rev(rho); rev(v);
    rebuild();
  }
  ViscousSolveStats solve(ImplicitViscositySolver& s, double tol, std::vector<Vec3>& out, std::uint64_t gen = 0) {
    out = v;
    return s.solve(P, nl, search, kernel, mu, rho, 1e-4, tol, 2000, 2, fluid, out, gen);
  }
  double max_change(const std::vector<Vec3>& a) const {  // max |a - v| over fluid
    double m = 0;
    for (const auto i : fluid) m = std::max(m, norm(a[i] - v[i]));
    return m;
  }
  double max_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) const {
    double m = 0;
    for (const auto i : fluid) m = std::max(m, norm(a[i] - b[i]));
    return m;
  }
};

Scene cube() { return test::load_scene("snow-cube-rest-3d.json"); }

// The 60 deg incline (incline-60-2d.json) run to 0.15 s on 2 threads with the given material overrides.
Simulation incline_60(const nlohmann::json& material) {
  const Scene s = test::load_scene("incline-60-2d.json", {{"material", material}});
  Simulation sim(s.solver, build_particles(s.solver, s.geometry), 2);
  while (sim.time() < 0.15) EXPECT_TRUE(sim.step());
  return sim;
}

// Two runs of one scene, particle by particle (by id): each run's mean along-slope (x) fluid velocity, and
// the largest difference of a particle's velocity between them, m/s.
struct VelocityComparison { double mean_a = 0, mean_b = 0, worst = 0; };
VelocityComparison compare_velocities(const Simulation& a, const Simulation& b) {
  VelocityComparison c;
  std::vector<Vec3> by_id(a.particles().size());
  for (std::size_t i = 0; i < a.particles().size(); ++i) by_id[a.particles().id[i]] = a.particles().v[i];
  std::size_t nf = 0;
  for (std::size_t i = 0; i < b.particles().size(); ++i) {
    if (!b.particles().is_fluid(i)) continue;
    const Vec3 vb = b.particles().v[i], va = by_id[b.particles().id[i]];
    c.mean_a += va.x; c.mean_b += vb.x; ++nf;
    c.worst = std::max(c.worst, norm(va - vb));
  }
  c.mean_a /= static_cast<double>(nf);
  c.mean_b /= static_cast<double>(nf);
  return c;
}

// The same trajectory to solver accuracy: a moving incline (> 0.1 m/s), mean along-slope velocities within
// 1e-4 of each other, every particle's within 1e-3 of the mean.
void expect_same_trajectory(const Simulation& a, const Simulation& b, const char* name_a, const char* name_b) {
  const VelocityComparison c = compare_velocities(a, b);
  std::printf("mean along-slope speed: %s %.6f m/s, %s %.6f m/s; worst particle difference %.2e m/s\n", name_a,
              c.mean_a, name_b, c.mean_b, c.worst);
  EXPECT_GT(c.mean_a, 0.1);
  EXPECT_LT(std::abs(c.mean_b - c.mean_a), 1e-4 * c.mean_a);
  EXPECT_LT(c.worst, 1e-3 * c.mean_a);
}

}  // namespace

TEST(ImplicitViscosity, IncompleteCholeskyMatchesJacobiInFewerIterations) {
  Problem pb(cube());
  ImplicitViscositySolver jac(Preconditioner::Jacobi), ic(Preconditioner::IncompleteCholesky);
  ic.set_blocks(2);
  std::vector<Vec3> vj, vi, vref;
  // Reference: Jacobi CG converged far below the tolerance.
  const auto ref = pb.solve(jac, 1e-12, vref);
  ASSERT_TRUE(ref.converged);
  const double dv = pb.max_change(vref);  // the viscous velocity change, m/s
  ASSERT_GT(dv, 0.01);
  const auto sj = pb.solve(jac, 1e-4, vj);
  const auto si = pb.solve(ic, 1e-4, vi);
  std::printf("cube dx 0.02 m, mu 1..1e4 Pa s: CG iterations to 1e-4: jacobi %d, incomplete_cholesky %d (factored "
              "%d, %.3f s); error vs reference / max dv: jacobi %.2e, ic %.2e\n",
              sj.iterations, si.iterations, si.factorized, si.factor_seconds, pb.max_diff(vj, vref) / dv,
              pb.max_diff(vi, vref) / dv);
  ASSERT_TRUE(sj.converged);
  ASSERT_TRUE(si.converged);
  EXPECT_TRUE(si.factorized);
  EXPECT_LE(si.iterations, sj.iterations);
  // Both resolve the velocity change to about the tolerance (the residual is 1e-4 of the starting one).
  EXPECT_LT(pb.max_diff(vj, vref), 1e-3 * dv);
  EXPECT_LT(pb.max_diff(vi, vref), 1e-3 * dv);
  // Converged tightly, the two preconditioners give one answer.
  const auto ti = pb.solve(ic, 1e-12, vi);
  ASSERT_TRUE(ti.converged);
  EXPECT_FALSE(ti.factorized);  // the factor from the first solve is reused
  EXPECT_LT(pb.max_diff(vi, vref), 1e-9 * dv);
}

TEST(ImplicitViscosity, FactorIsRebuiltWhenParticlesAreRenumbered) {
  Problem pb(cube());
  ImplicitViscositySolver ic(Preconditioner::IncompleteCholesky), stale(Preconditioner::IncompleteCholesky);
  ic.set_blocks(2);
  stale.set_blocks(2);
  std::vector<Vec3> out;
  ASSERT_TRUE(pb.solve(ic, 1e-4, out, 0).factorized);
  ASSERT_TRUE(pb.solve(stale, 1e-4, out, 0).factorized);
  pb.renumber();
  // A new numbering: the solver refactors and then does exactly what a fresh solver does.
  std::vector<Vec3> fresh_out;
  ImplicitViscositySolver fresh(Preconditioner::IncompleteCholesky);
  fresh.set_blocks(2);
  const auto sf = pb.solve(fresh, 1e-4, fresh_out, 1);
  const auto sr = pb.solve(ic, 1e-4, out, 1);
  EXPECT_TRUE(sr.factorized);
  EXPECT_EQ(sr.iterations, sf.iterations);
  EXPECT_EQ(pb.max_diff(out, fresh_out), 0.0);
  // Told nothing changed, a solver keeps the factor in the old numbering: still a valid (SPD) preconditioner,
  // so CG converges to the same answer, but in more iterations.
  std::vector<Vec3> stale_out;
  const auto ss = pb.solve(stale, 1e-4, stale_out, 0);
  std::printf("after renumbering: refactored %d iterations, stale factor %d\n", sr.iterations, ss.iterations);
  EXPECT_FALSE(ss.factorized);
  ASSERT_TRUE(ss.converged);
  EXPECT_GT(ss.iterations, sr.iterations);
  EXPECT_LT(pb.max_diff(stale_out, out), 1e-3 * pb.max_change(out));
}

TEST(ImplicitViscosity, FlowingRunWithRefactoringMatchesJacobi) {
  // The 60 deg incline accelerates to 0.45 m/s in 0.15 s: the neighbour list is rebuilt some 30 times, so
  // the factor goes stale as its pattern drifts, and is rebuilt by count or when the iterations rise.
  const Simulation j = incline_60({{"solver_preconditioner", "jacobi"}, {"solver_tolerance", 1e-6}});
  const Simulation ic = incline_60({{"solver_preconditioner", "incomplete_cholesky"}, {"solver_tolerance", 1e-6}});
  const auto& sj = j.viscous_solve_stats();
  const auto& si = ic.viscous_solve_stats();
  std::printf("incline 60, 0.15 s: %lld steps, %lld list builds; CG it/solve jacobi %.1f, ic %.1f; %lld factorisations\n",
              static_cast<long long>(ic.steps()), static_cast<long long>(ic.neighbor_list_builds()),
              static_cast<double>(sj.iterations) / sj.solves, static_cast<double>(si.iterations) / si.solves,
              static_cast<long long>(si.factorizations));
  ASSERT_EQ(j.steps(), ic.steps());
  EXPECT_GE(si.factorizations, 2);
  EXPECT_LT(si.iterations, sj.iterations);
  expect_same_trajectory(j, ic, "jacobi", "ic");
}

// The initial guess (solve's `guess`): started from v plus a guess near the answer, CG reaches the same
// solution - to the same tolerance, measured against v's residual - in fewer iterations; a bad guess is
// refused (CG starts from v and does what it does without one).
TEST(ImplicitViscosity, InitialGuessSavesIterationsNotAccuracy) {
  Problem pb(cube());
  ImplicitViscositySolver jac(Preconditioner::Jacobi);
  std::vector<Vec3> vref, plain, guessed, refused;
  ASSERT_TRUE(pb.solve(jac, 1e-12, vref).converged);
  const double dv = pb.max_change(vref);
  const auto sp = pb.solve(jac, 1e-4, plain);
  // A guess 10 % off the true change, as the last step's change is for a flow that evolves.
  std::vector<Vec3> g(pb.P.size(), Vec3{});
  for (const auto i : pb.fluid) g[i] = 0.9 * (vref[i] - pb.v[i]);
  guessed = pb.v;
  const auto sg = jac.solve(pb.P, pb.nl, pb.search, pb.kernel, pb.mu, pb.rho, 1e-4, 1e-4, 2000, 2, pb.fluid,
                            guessed, 0, &g);
  std::printf("initial guess 0.9 x the answer: %d CG iterations against %d from v; error / max dv %.2e vs %.2e\n",
              sg.iterations, sp.iterations, pb.max_diff(guessed, vref) / dv, pb.max_diff(plain, vref) / dv);
  ASSERT_TRUE(sp.converged);
  ASSERT_TRUE(sg.converged);
  EXPECT_TRUE(sg.guessed);
  EXPECT_LT(sg.iterations, sp.iterations);
  EXPECT_LT(pb.max_diff(guessed, vref), 1e-3 * dv);
  // A guess that points the wrong way is refused: the solve is the plain one.
  for (const auto i : pb.fluid) g[i] = -3.0 * (vref[i] - pb.v[i]);
  refused = pb.v;
  const auto sr = jac.solve(pb.P, pb.nl, pb.search, pb.kernel, pb.mu, pb.rho, 1e-4, 1e-4, 2000, 2, pb.fluid,
                            refused, 0, &g);
  ASSERT_TRUE(sr.converged);
  EXPECT_FALSE(sr.guessed);
  EXPECT_EQ(sr.iterations, sp.iterations);
  EXPECT_LT(pb.max_diff(refused, plain), 1e-12 * dv);
}

// The pair weights (implicit_viscosity.hpp's morris_pair_weight): the Simulation hands in the ones its
// half-step pass computed; handed in, pair_weights()' own give exactly the solve that computes them itself.
// They are symmetric to the last bit between the two rows of a fluid pair (so is the matrix CG needs), and
// negative exactly for wall partners within the support.
TEST(ImplicitViscosity, PairWeightsAreSymmetricAndGiveTheSolveItself) {
  Problem pb(cube());
  ImplicitViscositySolver jac(Preconditioner::Jacobi);
  std::vector<float> w;
  jac.pair_weights(pb.P, pb.nl, pb.search, pb.kernel, pb.rho, pb.fluid, 2, w);
  ASSERT_EQ(w.size(), pb.nl.index.size());
  const double r2max = 4.0 * pb.kernel.h() * pb.kernel.h();
  std::size_t fluid_pairs = 0, wall_pairs = 0, asymmetric = 0, wrong_sign = 0;
  for (const auto i : pb.fluid)
    for (std::uint32_t k = pb.nl.offset[i]; k < pb.nl.offset[i + 1]; ++k) {
      const std::uint32_t j = pb.nl.index[k];
      const double r2 = dot(pb.P.x[i] - pb.P.x[j], pb.P.x[i] - pb.P.x[j]);
      if (r2 >= r2max) { wrong_sign += w[k] != 0.0; continue; }
      if (!pb.P.is_fluid(j)) { ++wall_pairs; wrong_sign += !(w[k] < 0); continue; }
      ++fluid_pairs;
      wrong_sign += !(w[k] > 0);
      const auto* row = pb.nl.index.data();
      const auto at = std::find(row + pb.nl.offset[j], row + pb.nl.offset[j + 1], static_cast<std::uint32_t>(i));
      ASSERT_NE(at, row + pb.nl.offset[j + 1]);
      asymmetric += w[static_cast<std::size_t>(at - row)] != w[k];
    }
  EXPECT_GT(fluid_pairs, 10000u);
  EXPECT_GT(wall_pairs, 1000u);
  EXPECT_EQ(asymmetric, 0u);
  EXPECT_EQ(wrong_sign, 0u);
  std::vector<Vec3> own, given = pb.v;
  const auto so = pb.solve(jac, 1e-6, own);
  ImplicitViscositySolver other(Preconditioner::Jacobi);
  const auto sg = other.solve(pb.P, pb.nl, pb.search, pb.kernel, pb.mu, pb.rho, 1e-4, 1e-6, 2000, 2, pb.fluid,
                              given, 0, nullptr, &w);
  ASSERT_TRUE(so.converged);
  EXPECT_EQ(sg.iterations, so.iterations);
  EXPECT_EQ(pb.max_diff(given, own), 0.0);
}

// The CG runs in one parallel region whose dot products are sums of fixed blocks of rows, added in block
// order (implicit_viscosity.cpp), so a solve repeated on 3 threads gives the same bits, and so do 1 and 2
// threads; symmetric Gauss-Seidel, a serial sweep inside the region, converges to the same answer. The cube
// has more than one summation block, so a per-thread sum would show.
TEST(ImplicitViscosity, TeamSolveGivesTheSameBitsOnAnyThreadCount) {
  Problem pb(cube());
  ASSERT_GT(pb.fluid.size(), 3u * 128u);  // several summation blocks for each of 3 threads
  std::vector<Vec3> vref;
  ImplicitViscositySolver reference(Preconditioner::Jacobi);
  ASSERT_TRUE(pb.solve(reference, 1e-12, vref).converged);
  const double dv = pb.max_change(vref);
  ASSERT_GT(dv, 0.01);
  const auto run = [&](Preconditioner pc, int threads, std::vector<Vec3>& out) {
    ImplicitViscositySolver s(pc);
    out = pb.v;
    return s.solve(pb.P, pb.nl, pb.search, pb.kernel, pb.mu, pb.rho, 1e-4, 1e-6, 2000, threads, pb.fluid, out);
  };
  std::vector<Vec3> a, b, one, two, sgs;
  const auto sa = run(Preconditioner::Jacobi, 3, a);
  const auto sb = run(Preconditioner::Jacobi, 3, b);
  const auto s1 = run(Preconditioner::Jacobi, 1, one);
  const auto s2 = run(Preconditioner::Jacobi, 2, two);
  const auto ss = run(Preconditioner::SymmetricGaussSeidel, 2, sgs);
  std::printf("team CG to 1e-6: iterations jacobi 1/2/3 threads %d/%d/%d, sgs %d; error / max dv: %.2e / %.2e / "
              "%.2e, sgs %.2e\n", s1.iterations, s2.iterations, sa.iterations, ss.iterations,
              pb.max_diff(one, vref) / dv, pb.max_diff(two, vref) / dv, pb.max_diff(a, vref) / dv,
              pb.max_diff(sgs, vref) / dv);
  ASSERT_TRUE(sa.converged && sb.converged && s1.converged && s2.converged && ss.converged);
  EXPECT_EQ(sa.iterations, sb.iterations);
  EXPECT_EQ(sa.residual, sb.residual);
  EXPECT_EQ(pb.max_diff(a, b), 0.0);
  EXPECT_EQ(s1.iterations, sa.iterations);
  EXPECT_EQ(s2.iterations, sa.iterations);
  EXPECT_EQ(s1.residual, sa.residual);
  EXPECT_EQ(pb.max_diff(one, a), 0.0);
  EXPECT_EQ(pb.max_diff(two, a), 0.0);
  for (const auto* x : {&one, &two, &a, &sgs}) EXPECT_LT(pb.max_diff(*x, vref), 1e-5 * dv);
  EXPECT_LE(ss.iterations, s1.iterations);
}

// initial_guess extrapolated (2 dv^n - dv^(n-1)) against last_step on the accelerating 60 deg incline: fewer
// CG iterations, the same trajectory to solver accuracy (a tolerance of 1e-6, as above, so that the two
// runs' own solver errors are far below what is compared).
TEST(ImplicitViscosity, ExtrapolatedGuessSavesIterationsOnTheAcceleratingIncline) {
  const Simulation last = incline_60({{"solver_initial_guess", "last_step"}, {"solver_tolerance", 1e-6}});
  const Simulation ex = incline_60({{"solver_initial_guess", "extrapolated"}, {"solver_tolerance", 1e-6}});
  const auto& sl = last.viscous_solve_stats();
  const auto& se = ex.viscous_solve_stats();
  std::printf("incline 60, 0.15 s, tolerance 1e-6: CG it/solve last_step %.2f, extrapolated %.2f\n",
              static_cast<double>(sl.iterations) / sl.solves, static_cast<double>(se.iterations) / se.solves);
  ASSERT_EQ(last.steps(), ex.steps());
  EXPECT_LT(se.iterations, sl.iterations);
  expect_same_trajectory(last, ex, "last_step", "extrapolated");
}
