// Mapping outputs: ESRI ASCII grids (header, cell count, values read back, nodata, georeferenced rotations and
// resampling), footprint polygons against a brute-force cell test, and the deposit GeoJSON's structure.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "snowsph/map_outputs.hpp"

#include "scene_fixture.hpp"

using namespace snowsph;
using nlohmann::json;

namespace {

using test::temp_dir;

struct Asc {
  std::map<std::string, double> header;
  int ncols = 0, nrows = 0;
  std::vector<std::vector<double>> rows;  // as in the file: north first
  std::string text;
};

// A strict reader: six header lines in the standard order, then exactly nrows lines of ncols numbers.
Asc read_asc(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  Asc a;
  a.text = ss.str();
  std::istringstream in(a.text);
  for (const char* key : {"ncols", "nrows", "xllcorner", "yllcorner", "cellsize", "NODATA_value"}) {
    std::string k;
    double v;
    in >> k >> v;
    EXPECT_EQ(k, key);
    a.header[key] = v;
  }
  a.ncols = static_cast<int>(a.header["ncols"]);
  a.nrows = static_cast<int>(a.header["nrows"]);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::vector<double> row;
    for (double v; ls >> v;) row.push_back(v);
    EXPECT_TRUE(ls.eof()) << "unparsable token in: " << line;
    EXPECT_EQ(static_cast<int>(row.size()), a.ncols);
    a.rows.push_back(row);
  }
  EXPECT_EQ(static_cast<int>(a.rows.size()), a.nrows);
  return a;
}

PlanGrid numbered_grid(int nx, int ny, double x0 = 1.5, double y0 = -0.9, double cell = 0.02) {
  PlanGrid g = PlanGrid::make(x0, y0, cell, nx, ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) g.at(i, j) = 0.125 + i + 100.0 * j;  // distinct, exactly representable
  return g;
}

// Value of the map cell holding map point (e, n), read from the parsed file.
double asc_value_at(const Asc& a, double e, double n) {
  const double cell = a.header.at("cellsize");
  const int c = static_cast<int>(std::floor((e - a.header.at("xllcorner")) / cell));
  const int rs = static_cast<int>(std::floor((n - a.header.at("yllcorner")) / cell));  // from the south
  EXPECT_TRUE(c >= 0 && c < a.ncols && rs >= 0 && rs < a.nrows) << e << " " << n;
  if (!(c >= 0 && c < a.ncols && rs >= 0 && rs < a.nrows)) return std::nan("");
  return a.rows[static_cast<std::size_t>(a.nrows - 1 - rs)][static_cast<std::size_t>(c)];
}

}  // namespace

TEST(MapOutputs, AscHeaderCellCountAndValuesRoundTrip) {
  const auto dir = temp_dir("asc");
  const PlanGrid g = numbered_grid(7, 4);
  write_esri_ascii(dir / "g.asc", g, Georeference{});
  EXPECT_FALSE(std::filesystem::exists(dir / "g.asc.tmp"));
  const Asc a = read_asc(dir / "g.asc");
  EXPECT_EQ(a.ncols, 7);
  EXPECT_EQ(a.nrows, 4);
  EXPECT_DOUBLE_EQ(a.header.at("xllcorner"), 1.5);
  EXPECT_DOUBLE_EQ(a.header.at("yllcorner"), -0.9);
  EXPECT_DOUBLE_EQ(a.header.at("cellsize"), 0.02);
  EXPECT_EQ(a.header.at("NODATA_value"), -9999);
  // Top row of the file = highest y.
  for (int r = 0; r < a.nrows; ++r)
    for (int c = 0; c < a.ncols; ++c) EXPECT_EQ(a.rows[r][c], g.at(c, g.ny - 1 - r)) << r << "," << c;
  // Arbitrary doubles come back bit for bit (shortest round-trip formatting).
  PlanGrid h = PlanGrid::make(0, 0, 0.02, 2, 1);
  h.at(0, 0) = 0.1 + 0.2;
  h.at(1, 0) = 1.0 / 3.0;
  write_esri_ascii(dir / "h.asc", h, Georeference{});
  const Asc b = read_asc(dir / "h.asc");
  EXPECT_EQ(b.rows[0][0], 0.1 + 0.2);
  EXPECT_EQ(b.rows[0][1], 1.0 / 3.0);
}

TEST(MapOutputs, AscNonFiniteValuesAreNodata) {
  const auto dir = temp_dir("ascnan");
  PlanGrid g = numbered_grid(3, 2);
  g.at(0, 0) = std::numeric_limits<double>::quiet_NaN();
  g.at(2, 1) = std::numeric_limits<double>::infinity();
  g.at(1, 1) = -std::numeric_limits<double>::infinity();
  write_esri_ascii(dir / "n.asc", g, Georeference{}, -1234.5);
  const Asc a = read_asc(dir / "n.asc");
  EXPECT_EQ(a.text.find("nan"), std::string::npos);
  EXPECT_EQ(a.text.find("inf"), std::string::npos);
  EXPECT_EQ(a.header.at("NODATA_value"), -1234.5);
  EXPECT_EQ(a.rows[1][0], -1234.5);  // (0,0) is in the bottom row
  EXPECT_EQ(a.rows[0][2], -1234.5);
  EXPECT_EQ(a.rows[0][1], -1234.5);
  EXPECT_EQ(a.rows[1][1], g.at(1, 0));
}

// A multiple of 90 deg maps cell onto cell: every local cell centre lands in a map cell holding that
// cell's value, the raster has exactly nx*ny cells and no nodata, and the corner is the rotated extent's.
class MapOutputsAligned : public ::testing::TestWithParam<double> {};

TEST_P(MapOutputsAligned, GeoreferencedGridMapsCellOntoCell) {
  const double az = GetParam();
  const auto dir = temp_dir("ascrot");
  const PlanGrid g = numbered_grid(6, 3, 0.2, -0.03, 0.01);
  Georeference geo;
  geo.enabled = true;
  geo.easting_m = 612345.0;
  geo.northing_m = 5123456.0;
  geo.azimuth_deg = az;
  geo.epsg = 32632;
  write_esri_ascii(dir / "r.asc", g, geo);
  const Asc a = read_asc(dir / "r.asc");
  ASSERT_EQ(a.ncols * a.nrows, g.nx * g.ny);
  const bool swapped = std::fmod(std::abs(az), 180.0) == 0.0;  // downslope north/south: local x runs along N
  EXPECT_EQ(a.ncols, swapped ? g.ny : g.nx);
  EXPECT_EQ(a.nrows, swapped ? g.nx : g.ny);
  double emin = 1e300, nmin = 1e300;
  for (double x : {g.x0, g.x_max()})
    for (double y : {g.y0, g.y_max()}) {
      const auto [e, n] = geo.to_map(x, y);
      emin = std::min(emin, e);
      nmin = std::min(nmin, n);
    }
  EXPECT_NEAR(a.header.at("xllcorner"), emin, 1e-6);
  EXPECT_NEAR(a.header.at("yllcorner"), nmin, 1e-6);
  for (const auto& row : a.rows)
    for (double v : row) EXPECT_NE(v, -9999);
  std::set<double> seen;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const auto [x, y] = g.centre(i, j);
      const auto [e, n] = geo.to_map(x, y);
      EXPECT_EQ(asc_value_at(a, e, n), g.at(i, j)) << "cell " << i << "," << j << " az " << az;
      seen.insert(asc_value_at(a, e, n));
    }
  EXPECT_EQ(static_cast<int>(seen.size()), g.nx * g.ny);
}

INSTANTIATE_TEST_SUITE_P(MapOutputs, MapOutputsAligned, ::testing::Values(90.0, 180.0, 0.0, 270.0, -90.0));

TEST(MapOutputs, GeoreferenceFormulaPinned) {
  // E = E0 + x sin(az) - y cos(az), N = N0 + x cos(az) + y sin(az): +x downslope, +y to its left.
  auto check = [](double az, std::pair<double, double> ex, std::pair<double, double> ey) {
    const Georeference g{true, 100.0, 200.0, az, 0};
    const auto [e1, n1] = g.to_map(1, 0);
    const auto [e2, n2] = g.to_map(0, 1);
    EXPECT_NEAR(e1 - 100.0, ex.first, 1e-12) << az;
    EXPECT_NEAR(n1 - 200.0, ex.second, 1e-12) << az;
    EXPECT_NEAR(e2 - 100.0, ey.first, 1e-12) << az;
    EXPECT_NEAR(n2 - 200.0, ey.second, 1e-12) << az;
    const auto [x, y] = g.to_local(123.4, 187.6);
    const auto [e, n] = g.to_map(x, y);
    EXPECT_NEAR(e, 123.4, 1e-9);
    EXPECT_NEAR(n, 187.6, 1e-9);
  };
  check(0, {0, 1}, {-1, 0});     // downslope north: left is west
  check(90, {1, 0}, {0, 1});     // downslope east: left is north
  check(180, {0, -1}, {1, 0});   // downslope south: left is east
  check(270, {-1, 0}, {0, -1});  // downslope west: left is south
  check(30, {0.5, std::sqrt(3.0) / 2}, {-std::sqrt(3.0) / 2, 0.5});
  const Georeference off;  // not enabled: identity whatever the other fields
  EXPECT_EQ(off.to_map(3.5, -2.0), std::make_pair(3.5, -2.0));
}

TEST(MapOutputs, AscDownslopeSouthPutsTheTopEdgeInTheFirstRow) {
  // Azimuth 180: the slope's top edge (small x) is north, so it is the file's first row; the flume's
  // right side looking downslope (y < 0) is west, so local cell (0,0) is the first value of the file.
  const auto dir = temp_dir("asc180");
  const PlanGrid g = numbered_grid(5, 3, 0.0, -0.03, 0.01);
  write_esri_ascii(dir / "s.asc", g, Georeference{true, 0.0, 0.0, 180.0, 0});
  const Asc a = read_asc(dir / "s.asc");
  ASSERT_EQ(a.ncols, 3);
  ASSERT_EQ(a.nrows, 5);
  EXPECT_EQ(a.rows[0][0], g.at(0, 0));
  EXPECT_EQ(a.rows[0][2], g.at(0, 2));
  EXPECT_EQ(a.rows[4][0], g.at(4, 0));
  EXPECT_DOUBLE_EQ(a.header.at("xllcorner"), -0.03);
  EXPECT_DOUBLE_EQ(a.header.at("yllcorner"), -0.05);
}

TEST(MapOutputs, AscDownslopeEastIsTheLocalGridShifted) {
  // Azimuth 90: local x = east, local y = north, so the file equals the unreferenced one, shifted.
  const auto dir = temp_dir("asc90");
  const PlanGrid g = numbered_grid(4, 3, 0.0, -0.03, 0.01);
  Georeference geo{true, 1000.0, 2000.0, 90.0, 2056};
  write_esri_ascii(dir / "m.asc", g, geo);
  write_esri_ascii(dir / "l.asc", g, Georeference{});
  const Asc m = read_asc(dir / "m.asc"), l = read_asc(dir / "l.asc");
  EXPECT_EQ(m.rows, l.rows);
  EXPECT_DOUBLE_EQ(m.header.at("xllcorner"), 1000.0);
  EXPECT_DOUBLE_EQ(m.header.at("yllcorner"), 2000.0 - 0.03);
}

TEST(MapOutputs, AscThirtyDegreesIsResampled) {
  const auto dir = temp_dir("asc30");
  // A linear field, so a resampled value can be checked against the field at the map cell's centre.
  PlanGrid g = PlanGrid::make(0.0, -0.2, 0.02, 40, 20);
  auto f = [](double x, double y) { return 1.0 + 2.0 * x + 3.0 * y; };
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const auto [x, y] = g.centre(i, j);
      g.at(i, j) = f(x, y);
    }
  Georeference geo{true, 500000.0, 4000000.0, 30.0, 32633};
  write_esri_ascii(dir / "s.asc", g, geo);
  const Asc a = read_asc(dir / "s.asc");
  // Extent of the rotated rectangle (0.8 m x 0.4 m at 30 deg) by hand.
  const double s = 0.5, c = std::sqrt(3.0) / 2.0, L = 0.8, W = 0.4;
  const double width_e = L * s + W * c, height_n = L * c + W * s;
  EXPECT_EQ(a.ncols, static_cast<int>(std::ceil(width_e / 0.02 - 1e-7)));
  EXPECT_EQ(a.nrows, static_cast<int>(std::ceil(height_n / 0.02 - 1e-7)));
  // Corner: the lowest easting is the corner (x=0, y=+0.2): E0 - 0.2 cos(30); lowest northing (0, -0.2).
  EXPECT_NEAR(a.header.at("xllcorner"), 500000.0 - 0.2 * c, 1e-6);
  EXPECT_NEAR(a.header.at("yllcorner"), 4000000.0 - 0.2 * s, 1e-6);
  int data = 0;
  const double cell = 0.02, tol = std::hypot(2.0, 3.0) * cell * std::sqrt(0.5) + 1e-9;
  for (int r = 0; r < a.nrows; ++r)
    for (int col = 0; col < a.ncols; ++col) {
      const double v = a.rows[r][col];
      const double e = a.header.at("xllcorner") + (col + 0.5) * cell;
      const double n = a.header.at("yllcorner") + (a.nrows - 1 - r + 0.5) * cell;
      const auto [x, y] = geo.to_local(e, n);
      const bool in = x >= g.x0 && x < g.x_max() && y >= g.y0 && y < g.y_max();
      EXPECT_EQ(v != -9999, in) << r << "," << col;
      if (v == -9999) continue;
      ++data;
      EXPECT_NEAR(v, f(x, y), tol);
    }
  // Same area, up to the cells the rotated boundary cuts.
  EXPECT_NEAR(data, g.nx * g.ny, 0.1 * g.nx * g.ny);
}

// ---------------------------------------------------------------------------------------------------------
// Footprint polygons

namespace {

bool point_in_ring(const Ring& r, double px, double py) {
  bool in = false;
  for (std::size_t k = 0; k + 1 < r.size(); ++k) {
    const double x1 = r[k][0], y1 = r[k][1], x2 = r[k + 1][0], y2 = r[k + 1][1];
    if ((y1 > py) != (y2 > py) && px < x1 + (py - y1) * (x2 - x1) / (y2 - y1)) in = !in;
  }
  return in;
}

// Brute force: area, closure, orientation, simple rings, every cell centre inside the polygons exactly
// when the cell is filled, every hole inside its own outer ring.
void check_footprint(const PlanGrid& g, double thr, const std::vector<Polygon>& polys) {
  std::size_t count = 0;
  for (double v : g.value) count += std::isfinite(v) && v > thr;
  double area = 0;
  for (const auto& p : polys) {
    ASSERT_GE(p.outer.size(), 5u);
    EXPECT_EQ(p.outer.front(), p.outer.back());
    EXPECT_GT(ring_signed_area(p.outer), 0) << "outer ring not counter-clockwise";
    area += ring_signed_area(p.outer);
    std::set<std::array<double, 2>> uniq(p.outer.begin(), p.outer.end() - 1);
    EXPECT_EQ(uniq.size(), p.outer.size() - 1) << "outer ring visits a vertex twice";
    for (const auto& h : p.holes) {
      ASSERT_GE(h.size(), 5u);
      EXPECT_EQ(h.front(), h.back());
      EXPECT_LT(ring_signed_area(h), 0) << "hole not clockwise";
      area += ring_signed_area(h);
      std::set<std::array<double, 2>> hu(h.begin(), h.end() - 1);
      EXPECT_EQ(hu.size(), h.size() - 1) << "hole visits a vertex twice";
      // A hole lies within its outer ring: the midpoints of its edges are inside or on it; test the
      // midpoint nudged to the hole side (right of the clockwise edge = away from the filled cells).
      const double mx = 0.5 * (h[0][0] + h[1][0]), my = 0.5 * (h[0][1] + h[1][1]);
      const double dx = h[1][0] - h[0][0], dy = h[1][1] - h[0][1], len = std::hypot(dx, dy);
      EXPECT_TRUE(point_in_ring(p.outer, mx + 0.25 * g.cell * dy / len, my - 0.25 * g.cell * dx / len));
    }
  }
  EXPECT_NEAR(area, count * g.cell * g.cell, 1e-9 * (1 + count) * g.cell * g.cell);
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const auto [x, y] = g.centre(i, j);
      bool in = false;
      for (const auto& p : polys) {
        if (point_in_ring(p.outer, x, y)) in = !in;
        for (const auto& h : p.holes)
          if (point_in_ring(h, x, y)) in = !in;
      }
      const double v = g.at(i, j);
      EXPECT_EQ(in, std::isfinite(v) && v > thr) << "cell " << i << "," << j;
    }
}

PlanGrid from_rows(const std::vector<std::string>& rows_north_first, double cell = 0.02) {
  const int ny = static_cast<int>(rows_north_first.size()), nx = static_cast<int>(rows_north_first[0].size());
  PlanGrid g = PlanGrid::make(0.3, -0.1, cell, nx, ny);
  for (int r = 0; r < ny; ++r)
    for (int i = 0; i < nx; ++i) g.at(i, ny - 1 - r) = rows_north_first[r][i] == '#' ? 0.05 : 0.0;
  return g;
}

std::size_t total_holes(const std::vector<Polygon>& p) {
  std::size_t n = 0;
  for (const auto& q : p) n += q.holes.size();
  return n;
}

}  // namespace

TEST(MapOutputs, FootprintSingleCellAndRectangle) {
  auto g = from_rows({"...", ".#.", "..."});
  auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].outer.size(), 5u);
  check_footprint(g, 0.01, p);
  g = from_rows({"....", ".###", ".###"});
  p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].outer.size(), 5u) << "collinear vertices are removed";
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintHole) {
  const auto g = from_rows({"###", "#.#", "###"});
  const auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  ASSERT_EQ(p[0].holes.size(), 1u);
  EXPECT_NEAR(ring_signed_area(p[0].holes[0]), -g.cell * g.cell, 1e-15);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintTwoSeparateBlobs) {
  const auto g = from_rows({"##...", "##..#", "....#"});
  const auto p = footprint_polygons(g, 0.01);
  EXPECT_EQ(p.size(), 2u);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintDiagonalNeighboursAreSeparateParts) {
  const auto g = from_rows({".#", "#."});
  const auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 2u);
  for (const auto& q : p) EXPECT_NEAR(ring_signed_area(q.outer), g.cell * g.cell, 1e-15);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintHoleTouchingOuterRingOrAnotherHole) {
  // The hole (centre) touches the notch at one corner: one polygon, one hole, no ring through a vertex twice.
  auto g = from_rows({"##.", "#.#", "###"});
  auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].holes.size(), 1u);
  check_footprint(g, 0.01, p);
  // Two holes meeting at a corner.
  g = from_rows({"####", "##.#", "#.##", "####"});
  p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].holes.size(), 2u);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintIslandInsideAHole) {
  const auto g = from_rows({"#####", "#...#", "#.#.#", "#...#", "#####"});
  const auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(total_holes(p), 1u);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintFullAndEmptyGrid) {
  PlanGrid g = PlanGrid::make(0, 0, 0.02, 9, 5, 1.0);
  auto p = footprint_polygons(g, 0.01);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].outer.size(), 5u);
  EXPECT_TRUE(p[0].holes.empty());
  EXPECT_NEAR(ring_signed_area(p[0].outer), 9 * 5 * 0.02 * 0.02, 1e-15);
  check_footprint(g, 0.01, p);
  g = PlanGrid::make(0, 0, 0.02, 9, 5, 0.0);
  EXPECT_TRUE(footprint_polygons(g, 0.01).empty());
  g = PlanGrid::make(0, 0, 0.02, 0, 0);
  EXPECT_TRUE(footprint_polygons(g, 0.01).empty());
}

TEST(MapOutputs, FootprintThresholdIsStrictAndNanIsOutside) {
  PlanGrid g = PlanGrid::make(0, 0, 0.02, 3, 1, 0.01);
  g.at(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(footprint_polygons(g, 0.01).empty()) << "value == threshold is not in the footprint";
  g.at(0, 0) = 0.02;
  g.at(2, 0) = 0.02;
  const auto p = footprint_polygons(g, 0.01);
  EXPECT_EQ(p.size(), 2u);
  check_footprint(g, 0.01, p);
}

TEST(MapOutputs, FootprintRandomGridsAgainstBruteForce) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 300; ++trial) {
    const int nx = 1 + static_cast<int>(rng() % 14), ny = 1 + static_cast<int>(rng() % 11);
    const double fill = 0.2 + 0.6 * (rng() % 100) / 100.0;
    PlanGrid g = PlanGrid::make(-0.37, 0.11, 0.02, nx, ny);
    std::uniform_real_distribution<double> u(0, 1);
    for (double& v : g.value) v = u(rng) < fill ? 0.05 : 0.0;
    SCOPED_TRACE("trial " + std::to_string(trial));
    check_footprint(g, 0.01, footprint_polygons(g, 0.01));
    if (::testing::Test::HasFailure()) break;
  }
}

// ---------------------------------------------------------------------------------------------------------
// GeoJSON

namespace {

Ring ring_of(const json& r) {
  Ring out;
  for (const auto& p : r) out.push_back({p.at(0).get<double>(), p.at(1).get<double>()});
  return out;
}

}  // namespace

TEST(MapOutputs, GeoJsonStructureAndRightHandRule) {
  PlanGrid g = from_rows({"#####.", "#...#.", "#.#.#.", "#...#.", "#####.", "......", "##...."});
  for (double& v : g.value) v = v > 0 ? 0.04 : 0.002;  // below-threshold snow does not count
  for (const bool georef : {false, true}) {
    Georeference geo;
    if (georef) geo = {true, 612000.0, 5100000.0, 30.0, 32632};
    const json fc = deposit_geojson(g, 0.01, geo, {{"scene", "kato-a"}});
    // Round trip through text, as a reader would see it.
    const json j = json::parse(fc.dump());
    EXPECT_EQ(j.at("type"), "FeatureCollection");
    ASSERT_EQ(j.at("features").size(), 1u);
    const json& f = j["features"][0];
    EXPECT_EQ(f.at("type"), "Feature");
    EXPECT_EQ(f.at("geometry").at("type"), "MultiPolygon");
    const json& props = f.at("properties");
    const int cells = 16 + 1 + 2;  // frame, island, bar
    EXPECT_EQ(props.at("cells"), cells);
    EXPECT_NEAR(props.at("area_m2").get<double>(), cells * 0.02 * 0.02, 1e-12);
    EXPECT_NEAR(props.at("volume_m3").get<double>(), cells * 0.04 * 0.02 * 0.02, 1e-12);
    EXPECT_EQ(props.at("threshold_m"), 0.01);
    EXPECT_EQ(props.at("max_thickness_m"), 0.04);
    EXPECT_EQ(props.at("scene"), "kato-a");
    EXPECT_EQ(props.at("crs"), georef ? "EPSG:32632" : "local");
    EXPECT_EQ(j.contains("crs"), georef);
    if (georef) {
      EXPECT_EQ(j["crs"]["properties"]["name"], "urn:ogc:def:crs:EPSG::32632");
    }
    const json& polys = f["geometry"]["coordinates"];
    EXPECT_EQ(polys.size(), 3u);  // frame, island, bottom bar
    double area = 0;
    std::size_t holes = 0;
    for (const auto& poly : polys) {
      ASSERT_GE(poly.size(), 1u);
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const Ring r = ring_of(poly[k]);
        ASSERT_GE(r.size(), 4u);  // RFC 7946 3.1.6: a linear ring has >= 4 positions
        EXPECT_EQ(r.front(), r.back()) << "ring not closed";
        const double a = ring_signed_area(r);
        if (k == 0) EXPECT_GT(a, 0) << "exterior ring must be counter-clockwise";
        else EXPECT_LT(a, 0) << "hole must be clockwise";
        area += a;
        holes += k > 0;
      }
    }
    EXPECT_EQ(holes, 1u);
    // Map coordinates are rounded to 10 nm (doubles near 5e6 m resolve ~1 nm), so allow that much.
    EXPECT_NEAR(area, props.at("area_m2").get<double>(), georef ? 1e-7 : 1e-12);
    if (georef) {
      // Map coordinates: the first vertex lies near the origin's easting/northing, not near 0.
      const double e = polys[0][0][0][0].get<double>();
      EXPECT_GT(e, 611000.0);
    }
  }
}

TEST(MapOutputs, GeoJsonEmptyFootprintHasNullGeometry) {
  const PlanGrid g = PlanGrid::make(0, 0, 0.02, 4, 4, 0.005);
  const json j = deposit_geojson(g, 0.01, Georeference{}, json::object());
  ASSERT_EQ(j.at("features").size(), 1u);
  EXPECT_TRUE(j["features"][0].at("geometry").is_null());
  EXPECT_EQ(j["features"][0]["properties"]["area_m2"], 0.0);
  EXPECT_EQ(j["features"][0]["properties"]["volume_m3"], 0.0);
  EXPECT_EQ(j["features"][0]["properties"]["max_thickness_m"], 0.005);
}

TEST(MapOutputs, TextFileIsWrittenAtomically) {
  const auto dir = temp_dir("atomic");
  write_text_file_atomically(dir / "a.txt", "one");
  write_text_file_atomically(dir / "a.txt", "two\n");
  std::ifstream f(dir / "a.txt");
  std::string s((std::istreambuf_iterator<char>(f)), {});
  EXPECT_EQ(s, "two\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "a.txt.tmp"));
  EXPECT_THROW(write_text_file_atomically(dir / "no-such-dir" / "b.txt", "x"), std::runtime_error);
}
