// Error norms against analytic and experimental references (../shared/reference/README.md), shared by the
// tests and `snowsph study` (docs/studies.md). Plain functions of particle states and time series, plus the
// scene-aware forms that read a run's outputs (snapshots.h5, series.csv) and take the case's parameters
// from its Scene. Every error is dimensionless.
#pragma once
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "snowsph/scene.hpp"
#include "snowsph/snapshot_writer.hpp"
#include "snowsph/vec.hpp"

namespace snowsph {

// --- analytic solutions ---

// Newtonian plane Poiseuille start-up (Morris, Fox & Zhu 1997, J. Comput. Phys. 136, eq 21): plates at y = 0
// and y = L, body force F (m/s^2), kinematic viscosity nu (m^2/s), at rest at t = 0. Series to `terms` terms.
double morris_poiseuille_u(double y, double t, double L, double nu, double F, int terms = 200);

// Steady Bingham plane Poiseuille: walls at y = +-H (y from the centre line), driving G = rho g_x (Pa/m),
// yield stress tau_y (Pa), plastic viscosity mu_B (Pa s); plug |y| <= y0 = tau_y/G.
double bingham_poiseuille_u(double y, double G, double tau_y, double mu_B, double H);

// --- norms ---

// sqrt(sum (a-b)^2 / sum b^2) over paired values; empty when the reference is all zero.
std::optional<double> relative_l2(const std::vector<double>& value, const std::vector<double>& exact);

// Relative L2 error of pressure against rho0 g depth, depth = surface - x[up], over particles at least
// min_depth deep (the free-surface layer is excluded: its kernel is truncated).
std::optional<double> hydrostatic_pressure_error(const std::vector<Vec3>& x, const std::vector<double>& p, int up,
                                                 double surface, double rho0, double g, double min_depth);

// Relative L2 error of the along-flow velocity v[flow] against exact(x[across]).
std::optional<double> velocity_profile_error(const std::vector<Vec3>& x, const std::vector<Vec3>& v, int flow,
                                             int across, const std::function<double(double)>& exact);

// --- tables and series ---

using Table = std::vector<std::pair<double, double>>;
// A reference table: '#' comment lines, a column-name line, then rows "a,b" (tests/data, ../shared/reference).
Table read_reference_table(const std::filesystem::path& file);

// A CSV with a header line (series.csv, front.csv): column name -> values. Throws on a missing file.
std::map<std::string, std::vector<double>> read_csv_columns(const std::filesystem::path& file);

// y(t) by linear interpolation in the increasing times t; empty outside [t.front(), t.back()].
std::optional<double> interpolate(const std::vector<double>& t, const std::vector<double>& y, double at);

// RMS of Z(T) - Z_ref over the table's points (T, Z_ref), the simulated series given as (t, Z) with
// T = t * time_scale. Empty (with reason) when the series does not cover a point.
struct ErrorValue {
  std::optional<double> value;
  std::string reason;  // why there is no value
};
ErrorValue front_rms_error(const std::vector<double>& t, const std::vector<double>& Z, const Table& ref,
                           double time_scale);

// RMS of a(t) - b(t) over a's times inside b's time range (b interpolated): the avalanche front against
// the finest level. Empty when they share no time.
std::optional<double> series_rms_difference(const std::vector<double>& ta, const std::vector<double>& a,
                                            const std::vector<double>& tb, const std::vector<double>& b);

// --- case errors from a scene and its run's outputs ---

// Still water: pressure vs rho0 g depth below the first fluid block's initial top, deeper than 2 dx.
ErrorValue still_water_pressure_error(const Scene& s, const SnapshotFrame& f);
// Newtonian Poiseuille (Morris et al.): channel = the first fluid block's extent across (axis 1), nu = mu/rho0,
// F = gravity along axis 0, at the frame's time.
ErrorValue poiseuille_newtonian_error(const Scene& s, const SnapshotFrame& f);
// Steady Bingham Poiseuille: channel centred on the first fluid block, G = rho0 g_x, tau_y = cohesion
// (tan_phi must be 0: a pressure-dependent yield stress has no such solution), mu_B = plastic viscosity.
ErrorValue poiseuille_bingham_error(const Scene& s, const SnapshotFrame& f);
// Dam break: RMS of front_Z (series.csv) vs the table, T = t sqrt(2 g / a), a = the front metric's scale.
ErrorValue dambreak_front_error(const Scene& s, const std::map<std::string, std::vector<double>>& series,
                                const Table& ref);

}  // namespace snowsph
