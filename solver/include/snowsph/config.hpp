// The solver's typed configuration: everything the numerical core needs, already validated (scene_json.cpp
// turns a scene file into this; the core never sees JSON). Units are SI and stated beside each field.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <string>

#include "snowsph/flume.hpp"
#include "snowsph/neighbor_search.hpp"
#include "snowsph/rheology.hpp"
#include "snowsph/vec.hpp"

namespace snowsph {

// Monaghan (1992) artificial viscosity, Abdelrazek et al. (2014) eq 31-34.
struct ArtificialViscosity {
  double alpha = 0.01;    // linear (shear/bulk) coefficient, -
  double beta = 1.0;      // quadratic (shock) coefficient, -
  double epsilon = 0.01;  // singularity guard: mu_ij = h v.r / (r^2 + epsilon h^2), -
};

// Density diffusion (delta-SPH), Molteni & Colagrossi (2009) with the hydrostatic correction of Fourtakas
// et al. (2019): damps the acoustic noise of weakly compressible SPH without smearing the hydrostatic density
// profile. Not part of Abdelrazek et al.'s model; off unless a scene asks for it.
struct DensityDiffusion {
  double delta = 0;  // 0 = off; 0.1 is the usual value
};

enum class MaterialModel { Newtonian, BinghamMohrCoulomb };
inline const char* to_string(MaterialModel m) {
  return m == MaterialModel::Newtonian ? "newtonian" : "bingham_mohr_coulomb";
}

// How the viscous term is integrated. explicit: in the force pass (stress-tensor form, eq 25-28), with mu_eq
// capped for bingham_mohr_coulomb and the time step bounded by 0.125 h^2 rho / mu. implicit: a backward-Euler
// solve each step (implicit_viscosity.hpp), mu_eq uncapped, the time step free of the viscous bound.
enum class ViscosityTreatment { Explicit, Implicit };
inline const char* to_string(ViscosityTreatment t) { return t == ViscosityTreatment::Explicit ? "explicit" : "implicit"; }

// The SPH form of the viscous force. morris: Morris, Fox & Zhu (1997) eq 30, with their no-slip wall
// extrapolation; the implicit solve uses the same operator. stress_tensor: the paper's eq 25 with the stress
// mu eps from the velocity gradient (eq 26-28); explicit only, and inaccurate next to walls (docs/validation.md).
enum class ViscousOperator { Morris, StressTensor };

// The walls' no-slip factor beta = 1 + d_b/d_i in the viscous terms and the velocity gradient
// (physics::no_slip_ratio; docs/validation.md "The walls' no-slip factor"). ratio_capped: d_b/d_i capped at
// 1.5, beta <= 2.5, the linear extrapolation for every pair with d_b <= 1.5 d_i (the default: the more
// accurate on the Bingham flow). morris1997: beta itself capped at 1.5, as Morris, Fox & Zhu (1997) do (the
// more accurate on the Newtonian flow).
enum class WallNoSlip { RatioCapped, Morris1997 };
inline const char* to_string(WallNoSlip w) { return w == WallNoSlip::Morris1997 ? "morris1997" : "ratio_capped"; }

// Where the neighbours come from (cell_scan.hpp): a Verlet list built every few steps, or a scan of the grid's
// cells at every evaluation (no list in memory; inviscid fluids only, the viscous forms walk the list).
enum class NeighborStorage { VerletList, CellScan };

// The implicit solve's CG preconditioner (implicit_viscosity.hpp says what each costs).
enum class Preconditioner { Jacobi, SymmetricGaussSeidel, IncompleteCholesky };
inline const char* to_string(Preconditioner p) {
  return p == Preconditioner::Jacobi ? "jacobi"
         : p == Preconditioner::SymmetricGaussSeidel ? "symmetric_gauss_seidel" : "incomplete_cholesky";
}

// Where the implicit solve's CG starts (material.solver_initial_guess): from the explicit velocities v*, from
// v* plus the last solve's velocity change, or plus that change extrapolated from the last two steps,
// 2 dv^n - dv^(n-1) (with one Picard pass only; with more, the last change).
enum class InitialGuess { Explicit, LastStep, Extrapolated };
inline const char* to_string(InitialGuess g) {
  return g == InitialGuess::Explicit ? "explicit" : g == InitialGuess::LastStep ? "last_step" : "extrapolated";
}

struct Material {
  MaterialModel model = MaterialModel::Newtonian;
  ViscosityTreatment treatment = ViscosityTreatment::Explicit;
  ViscousOperator viscous_operator = ViscousOperator::Morris;
  WallNoSlip wall_no_slip = WallNoSlip::RatioCapped;
  // The largest d_b/d_i the no-slip factor takes: beta <= 1 + this.
  double no_slip_ratio_max() const { return wall_no_slip == WallNoSlip::Morris1997 ? 0.5 : 1.5; }
  double solver_tolerance = 1e-4;  // implicit: CG residual relative to the starting one (the viscous impulse)
  int solver_max_iterations = 500; // implicit: a solve that needs more stops the run as unstable
  int solver_picard_iterations = 1;  // implicit bingham: most solves per step, mu_eq re-evaluated between them
  double solver_picard_tolerance = 1e-3;  // stop re-solving when the velocities change less than this, relative
  Preconditioner solver_preconditioner = Preconditioner::Jacobi;  // implicit: CG preconditioner
  InitialGuess solver_initial_guess = InitialGuess::Extrapolated;  // implicit: where CG starts
  int solver_refactor_interval = 20;  // implicit, incomplete_cholesky: most solves on one factor (0: no limit)
  double viscosity = 0.0;  // newtonian: dynamic viscosity mu, Pa s; 0 skips the viscous pass entirely
  rheology::BinghamMohrCoulomb bingham;  // bingham_mohr_coulomb parameters
  // Explicit treatment: mu_eq is clamped to this, Pa s. 0 = automatic: the larger of 0.125 h rho0 c0 / C (the
  // viscosity whose viscous time-step limit 0.125 h^2 rho0/mu equals the Courant limit C h/c0, so the cap costs
  // no extra steps) and 30 mu_B (a capped plug then shears about mu_B/mu_cap ~ 3 % as fast as the flow).
  double viscosity_cap = 0.0;
  bool viscous() const { return model == MaterialModel::BinghamMohrCoulomb || viscosity > 0; }
};

// The neighbour list's Verlet skin as a fraction of the support 2h (simulation.cpp): the search radius is
// 2h (1 + skin), so a periodic axis must span at least 3 such radii.
constexpr double kNeighborSkinFraction = 0.1;

struct SolverConfig {
  int dim = 3;
  Vec3 gravity{0, 0, -9.81};   // m/s^2
  double dx = 0.01;            // particle spacing, m
  double h_factor = 1.3;       // smoothing length h = h_factor dx
  double rho0 = 1000;          // reference density, kg/m^3
  double gamma = 7;            // Tait exponent, eq 29
  double sound_speed_factor = 10;  // c0 = factor * sqrt(2 g H), eq 30
  double reference_depth = 0.1;    // H, m
  double sound_speed = 0;          // c0 given directly, m/s; 0 derives it from the factor and H
  Material material;
  ArtificialViscosity art_visc;
  DensityDiffusion density_diffusion;
  // Monaghan (2000) artificial stress, epsilon (0 = off): physics::artificial_stress().
  double artificial_stress = 0;
  double cfl = 0.2;            // Courant number C in dt = C min(...)
  double density_ratio_min = 0.8;  // stop as unstable when a fluid rho/rho0 leaves [min, max]
  double density_ratio_max = 1.25;
  Box domain;                  // a particle outside it has escaped (unstable)
  std::array<bool, 3> periodic{false, false, false};
  // Boundary particles that no fluid particle can reach (none in their neighbour cells when the list is built)
  // are skipped entirely: not binned, no density update, no neighbour work. Results are unchanged.
  bool skip_unreached_boundary = true;
  NeighborStorage neighbors = NeighborStorage::VerletList;
  LossRule loss;               // flume scenes: fluid that fell off is removed and counted

  double h() const { return h_factor * dx; }
  double g_magnitude() const { return norm(gravity); }
  double c0() const { return sound_speed > 0 ? sound_speed : sound_speed_factor * std::sqrt(2.0 * g_magnitude() * reference_depth); }
  double tait_B() const { return c0() * c0() * rho0 / gamma; }
  double viscosity_cap() const {
    if (material.viscosity_cap > 0) return material.viscosity_cap;
    return std::max(0.125 * h() * rho0 * c0() / cfl, 30.0 * material.bingham.plastic_viscosity);
  }
  double particle_mass() const { return rho0 * (dim == 2 ? dx * dx : dx * dx * dx); }
};

}  // namespace snowsph
