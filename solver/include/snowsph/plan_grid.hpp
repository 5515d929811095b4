// A plan-view raster (deposit thickness, peak speed) in the scene's local frame, and the optional
// georeference that places that frame on a map. Header-only: the metrics fill grids, the output writers
// (map_outputs.hpp) turn them into ESRI ASCII grids and GeoJSON.
//
// Local plan frame (docs/output-format.md): x horizontal downslope (m), y lateral, +y to the left looking
// downslope. That is a right-handed frame seen from above, so a map rotation never mirrors it.
#pragma once
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace snowsph {

struct PlanGrid {
  double x0 = 0, y0 = 0;  // lower-left corner of cell (0,0), m
  double cell = 0.02;     // square cell size, m
  int nx = 0, ny = 0;
  // Row-major, index j*nx+i; cell (i,j) covers [x0+i*cell, x0+(i+1)*cell) x [y0+j*cell, y0+(j+1)*cell).
  std::vector<double> value;

  static PlanGrid make(double x0, double y0, double cell, int nx, int ny, double fill = 0.0) {
    PlanGrid g;
    g.x0 = x0; g.y0 = y0; g.cell = cell; g.nx = nx; g.ny = ny;
    g.value.assign(static_cast<std::size_t>(nx > 0 && ny > 0 ? nx : 0) * static_cast<std::size_t>(ny > 0 ? ny : 0), fill);
    return g;
  }
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i); }
  bool contains(int i, int j) const { return i >= 0 && j >= 0 && i < nx && j < ny; }
  double& at(int i, int j) { return value[index(i, j)]; }
  double at(int i, int j) const { return value[index(i, j)]; }
  std::pair<double, double> centre(int i, int j) const { return {x0 + (i + 0.5) * cell, y0 + (j + 0.5) * cell}; }
  double x_max() const { return x0 + nx * cell; }
  double y_max() const { return y0 + ny * cell; }
  // Cell holding point (x, y), or false when it lies outside the grid. floor() keeps the half-open
  // convention: a point on an inner cell edge belongs to the cell above/right of it.
  bool cell_of(double x, double y, int& i, int& j) const {
    if (!(cell > 0)) return false;
    const double fi = std::floor((x - x0) / cell), fj = std::floor((y - y0) / cell);
    if (!(fi >= 0 && fj >= 0 && fi < nx && fj < ny)) return false;
    i = static_cast<int>(fi);
    j = static_cast<int>(fj);
    return true;
  }
  bool consistent() const {
    return nx >= 0 && ny >= 0 && cell > 0 && value.size() == static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  }
};

// Places the local plan frame on a projected map (easting/northing in metres, e.g. a UTM zone). The local
// origin (x = y = 0) sits at (easting_m, northing_m); azimuth_deg is the map bearing of local +x (the
// downslope direction), clockwise from grid north. Local +y is 90 deg counter-clockwise of +x (to the left
// looking downslope). Not for geographic CRSs (degrees): the offsets are metres.
struct Georeference {
  bool enabled = false;
  double easting_m = 0, northing_m = 0;
  double azimuth_deg = 90;  // 90: downslope = east, so local y = north and the map is the local frame shifted
  int epsg = 0;             // 0: unknown CRS

  // sin/cos of the azimuth, exact (0, +-1) at multiples of 90 deg so that such grids map cell onto cell
  // without a rounding residue.
  std::pair<double, double> sin_cos() const {
    const double q = azimuth_deg / 90.0;
    const double r = std::round(q);
    if (std::abs(q - r) < 1e-12) {
      const int k = ((static_cast<int>(std::fmod(r, 4.0)) % 4) + 4) % 4;
      static constexpr double s[4] = {0, 1, 0, -1}, c[4] = {1, 0, -1, 0};
      return {s[k], c[k]};
    }
    const double a = azimuth_deg * (3.14159265358979323846 / 180.0);
    return {std::sin(a), std::cos(a)};
  }
  bool axis_aligned() const {
    const double q = azimuth_deg / 90.0;
    return std::abs(q - std::round(q)) < 1e-12;
  }
  // E = E0 + x sin(az) - y cos(az), N = N0 + x cos(az) + y sin(az); the identity when not enabled.
  std::pair<double, double> to_map(double x, double y) const {
    if (!enabled) return {x, y};
    const auto [s, c] = sin_cos();
    return {easting_m + x * s - y * c, northing_m + x * c + y * s};
  }
  // Inverse of to_map (a rotation, so the transpose).
  std::pair<double, double> to_local(double e, double n) const {
    if (!enabled) return {e, n};
    const auto [s, c] = sin_cos();
    const double de = e - easting_m, dn = n - northing_m;
    return {de * s + dn * c, -de * c + dn * s};
  }
};

}  // namespace snowsph
