#include "snowsph/map_outputs.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace snowsph {
namespace {

// Shortest text that reads back to the same double (C++17 to_chars), so a raster round-trips exactly.
void append_number(std::string& out, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

// Coordinates rounded to a nanometre (10 nm for map coordinates beyond 1000 km, where a double resolves
// ~1 nm anyway): the exact value of x0 + i*cell is noise below that, and "0.06" reads better than
// "0.060000000000000005" in a GeoJSON.
double tidy(double v) {
  const double q = std::abs(v) < 1e6 ? 1e9 : 1e8;
  return std::round(v * q) / q;
}

}  // namespace

void write_text_file_atomically(const std::filesystem::path& file, const std::string& text) {
  const auto tmp = std::filesystem::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + ": " + ec.message());
}

// ---------------------------------------------------------------------------------------------------------
// Rasters

MapRaster to_map_raster(const PlanGrid& g, const Georeference& geo) {
  if (!g.consistent()) throw std::invalid_argument("to_map_raster: grid size does not match nx*ny or cell <= 0");
  MapRaster m;
  m.cell = g.cell;
  if (g.nx == 0 || g.ny == 0) {
    const auto [e, n] = geo.to_map(g.x0, g.y0);
    m.xll = e; m.yll = n;
    return m;
  }
  // Extent of the rotated grid: the bounding box of its four corners.
  double emin = std::numeric_limits<double>::infinity(), emax = -emin, nmin = emin, nmax = -emin;
  for (const double x : {g.x0, g.x_max()})
    for (const double y : {g.y0, g.y_max()}) {
      const auto [e, n] = geo.to_map(x, y);
      emin = std::min(emin, e); emax = std::max(emax, e);
      nmin = std::min(nmin, n); nmax = std::max(nmax, n);
    }
  m.xll = emin;
  m.yll = nmin;
  // At multiples of 90 deg (exact trig, see Georeference::sin_cos) the extent is nx or ny cells up to
  // rounding; the small tolerance keeps ceil from adding a spurious column.
  m.ncols = std::max(1, static_cast<int>(std::ceil((emax - emin) / g.cell - 1e-7)));
  m.nrows = std::max(1, static_cast<int>(std::ceil((nmax - nmin) / g.cell - 1e-7)));
  m.value.assign(static_cast<std::size_t>(m.ncols) * static_cast<std::size_t>(m.nrows),
                 std::numeric_limits<double>::quiet_NaN());
  // Nearest-cell resampling: each map cell takes the local cell holding its centre. Map cell centres land
  // on local cell centres when the azimuth is a multiple of 90 deg, so that case is an exact permutation.
  for (int r = 0; r < m.nrows; ++r)
    for (int c = 0; c < m.ncols; ++c) {
      const auto [x, y] = geo.to_local(emin + (c + 0.5) * g.cell, nmin + (r + 0.5) * g.cell);
      int i = 0, j = 0;
      if (g.cell_of(x, y, i, j)) m.value[static_cast<std::size_t>(r) * m.ncols + c] = g.at(i, j);
    }
  return m;
}

void write_esri_ascii(const std::filesystem::path& file, const PlanGrid& grid, const Georeference& geo,
                      double nodata) {
  if (!std::isfinite(nodata)) throw std::invalid_argument("write_esri_ascii: nodata must be finite");
  const MapRaster m = to_map_raster(grid, geo);
  std::string s;
  s.reserve(64 + m.value.size() * 8);
  s += "ncols         " + std::to_string(m.ncols) + "\n";
  s += "nrows         " + std::to_string(m.nrows) + "\n";
  s += "xllcorner     "; append_number(s, m.xll); s += "\n";
  s += "yllcorner     "; append_number(s, m.yll); s += "\n";
  s += "cellsize      "; append_number(s, m.cell); s += "\n";
  s += "NODATA_value  "; append_number(s, nodata); s += "\n";
  // The format lists the northernmost row first.
  for (int r = m.nrows - 1; r >= 0; --r) {
    for (int c = 0; c < m.ncols; ++c) {
      if (c) s += ' ';
      const double v = m.value[static_cast<std::size_t>(r) * m.ncols + c];
      append_number(s, std::isfinite(v) ? v : nodata);
    }
    s += '\n';
  }
  write_text_file_atomically(file, s);
}

// ---------------------------------------------------------------------------------------------------------
// Footprint polygons

double ring_signed_area(const Ring& ring) {
  // Relative to the first vertex: with map coordinates (~5e6 m) the plain shoelace products would cancel
  // away the area of a metre-sized footprint.
  if (ring.empty()) return 0;
  const double ox = ring[0][0], oy = ring[0][1];
  double a = 0;
  for (std::size_t k = 0; k + 1 < ring.size(); ++k)
    a += (ring[k][0] - ox) * (ring[k + 1][1] - oy) - (ring[k + 1][0] - ox) * (ring[k][1] - oy);
  return 0.5 * a;
}

namespace {

// Lattice point (i, j) = corner x0 + i*cell, y0 + j*cell; integer arithmetic while tracing keeps every
// comparison exact.
struct LatticeRing {
  std::vector<std::array<int, 2>> pts;  // closed: front() == back()
  std::int64_t area2 = 0;               // twice the signed area, in cells
};

std::int64_t area2_of(const std::vector<std::array<int, 2>>& p) {
  std::int64_t a = 0;
  for (std::size_t k = 0; k + 1 < p.size(); ++k)
    a += static_cast<std::int64_t>(p[k][0]) * p[k + 1][1] - static_cast<std::int64_t>(p[k + 1][0]) * p[k][1];
  return a;
}

// Even-odd test of a point that never lies on a lattice edge (a cell centre).
bool inside(const std::vector<std::array<int, 2>>& p, double px, double py) {
  bool in = false;
  for (std::size_t k = 0; k + 1 < p.size(); ++k) {
    const double x1 = p[k][0], y1 = p[k][1], x2 = p[k + 1][0], y2 = p[k + 1][1];
    if ((y1 > py) != (y2 > py) && px < x1 + (py - y1) * (x2 - x1) / (y2 - y1)) in = !in;
  }
  return in;
}

// Drops vertices in the middle of straight runs; the ring stays closed.
std::vector<std::array<int, 2>> simplify(const std::vector<std::array<int, 2>>& closed) {
  const std::size_t n = closed.size() - 1;  // distinct vertices
  std::vector<std::array<int, 2>> out;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& a = closed[(k + n - 1) % n];
    const auto& b = closed[k];
    const auto& c = closed[(k + 1) % n];
    const long cross = static_cast<long>(b[0] - a[0]) * (c[1] - b[1]) - static_cast<long>(b[1] - a[1]) * (c[0] - b[0]);
    if (cross != 0) out.push_back(b);
  }
  out.push_back(out.front());
  return out;
}

}  // namespace

std::vector<Polygon> footprint_polygons(const PlanGrid& g, double threshold) {
  if (!g.consistent()) throw std::invalid_argument("footprint_polygons: grid size does not match nx*ny or cell <= 0");
  const int nx = g.nx, ny = g.ny;
  auto filled = [&](int i, int j) {
    if (!g.contains(i, j)) return false;
    const double v = g.at(i, j);
    return std::isfinite(v) && v > threshold;
  };
  auto vid = [&](int i, int j) { return j * (nx + 1) + i; };

  // Boundary edges of the cell union, directed with the filled side on the left (each cell's sides taken
  // counter-clockwise); an edge between two filled cells cancels and is never made. Direction 0 +x, 1 +y,
  // 2 -x, 3 -y. Every lattice vertex then has as many outgoing as incoming edges (0, 1 or 2).
  struct Edge { int from, to, dir; };
  std::vector<Edge> edges;
  std::vector<std::array<int, 2>> out(static_cast<std::size_t>(nx + 1) * (ny + 1), {-1, -1});
  auto add = [&](int i0, int j0, int i1, int j1, int dir) {
    const int e = static_cast<int>(edges.size());
    edges.push_back({vid(i0, j0), vid(i1, j1), dir});
    auto& o = out[vid(i0, j0)];
    (o[0] < 0 ? o[0] : o[1]) = e;
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (!filled(i, j)) continue;
      if (!filled(i, j - 1)) add(i, j, i + 1, j, 0);
      if (!filled(i + 1, j)) add(i + 1, j, i + 1, j + 1, 1);
      if (!filled(i, j + 1)) add(i + 1, j + 1, i, j + 1, 2);
      if (!filled(i - 1, j)) add(i, j + 1, i, j, 3);
    }

  // Walk closed trails. At a vertex where two filled cells meet only at a corner there are two ways on;
  // the left turn hugs the filled cell we came along (corner neighbours become separate parts). A trail
  // may still pass such a vertex twice (a hole touching its outer ring, two holes touching); it is split
  // there into simple rings. The split re-pairs the edges at that vertex, so the final rings are the same
  // whichever turn is preferred: every ring is simple and filled cells are 4-connected.
  std::vector<char> used(edges.size(), 0);
  std::vector<LatticeRing> rings;
  auto point = [&](int v) { return std::array<int, 2>{v % (nx + 1), v / (nx + 1)}; };
  for (std::size_t e0 = 0; e0 < edges.size(); ++e0) {
    if (used[e0]) continue;
    std::vector<int> trail{edges[e0].from};
    int e = static_cast<int>(e0);
    while (e >= 0) {
      used[e] = 1;
      trail.push_back(edges[e].to);
      const auto& o = out[edges[e].to];
      int next = -1;
      for (const int turn : {1, 0, 3}) {  // left, straight, right
        for (const int c : o)
          if (c >= 0 && !used[c] && edges[c].dir == (edges[e].dir + turn) % 4) { next = c; break; }
        if (next >= 0) break;
      }
      e = next;
    }
    if (trail.back() != trail.front()) throw std::logic_error("footprint_polygons: open boundary trail");
    trail.pop_back();
    // Split at repeated vertices: a stack of the open path; meeting a vertex already on it closes a loop.
    std::vector<int> stack;
    std::unordered_map<int, std::size_t> pos;
    auto emit = [&](std::vector<int>::const_iterator b, std::vector<int>::const_iterator end, int close) {
      LatticeRing r;
      for (auto it = b; it != end; ++it) r.pts.push_back(point(*it));
      r.pts.push_back(point(close));
      r.pts = simplify(r.pts);
      r.area2 = area2_of(r.pts);
      rings.push_back(std::move(r));
    };
    for (const int v : trail) {
      const auto it = pos.find(v);
      if (it == pos.end()) {
        pos[v] = stack.size();
        stack.push_back(v);
        continue;
      }
      const std::size_t p = it->second;
      emit(stack.begin() + static_cast<std::ptrdiff_t>(p), stack.end(), v);
      for (std::size_t k = p + 1; k < stack.size(); ++k) pos.erase(stack[k]);
      stack.resize(p + 1);
    }
    if (stack.size() > 1) emit(stack.begin(), stack.end(), stack.front());
  }

  // Counter-clockwise rings are outer boundaries, clockwise ones holes. A hole belongs to the smallest
  // outer ring around the empty cell just right of its first edge (inside the hole by construction).
  std::vector<std::size_t> outer_idx;
  for (std::size_t k = 0; k < rings.size(); ++k)
    if (rings[k].area2 > 0) outer_idx.push_back(k);
  std::vector<Polygon> polys(outer_idx.size());
  auto to_xy = [&](const std::vector<std::array<int, 2>>& pts) {
    Ring r;
    r.reserve(pts.size());
    for (const auto& p : pts) r.push_back({g.x0 + p[0] * g.cell, g.y0 + p[1] * g.cell});
    return r;
  };
  for (std::size_t k = 0; k < outer_idx.size(); ++k) polys[k].outer = to_xy(rings[outer_idx[k]].pts);
  for (const auto& h : rings) {
    if (h.area2 >= 0) continue;
    const auto& a = h.pts[0];
    const auto& b = h.pts[1];
    const int dx = (b[0] > a[0]) - (b[0] < a[0]), dy = (b[1] > a[1]) - (b[1] < a[1]);
    const double px = a[0] + 0.5 * dx + 0.5 * dy, py = a[1] + 0.5 * dy - 0.5 * dx;  // right-hand side cell centre
    std::size_t best = outer_idx.size();
    for (std::size_t k = 0; k < outer_idx.size(); ++k) {
      const auto& o = rings[outer_idx[k]];
      if (inside(o.pts, px, py) && (best == outer_idx.size() || o.area2 < rings[outer_idx[best]].area2)) best = k;
    }
    if (best == outer_idx.size()) throw std::logic_error("footprint_polygons: hole outside every outer ring");
    polys[best].holes.push_back(to_xy(h.pts));
  }
  return polys;
}

// ---------------------------------------------------------------------------------------------------------
// GeoJSON

nlohmann::json deposit_geojson(const PlanGrid& t, double threshold, const Georeference& geo,
                               const nlohmann::json& extra_properties) {
  using nlohmann::json;
  const std::vector<Polygon> polys = footprint_polygons(t, threshold);
  std::size_t cells = 0;
  double volume = 0, max_t = 0;
  for (const double v : t.value) {
    if (!std::isfinite(v)) continue;
    max_t = std::max(max_t, v);
    if (v > threshold) { ++cells; volume += v * t.cell * t.cell; }
  }
  auto ring_json = [&](const Ring& r) {
    json a = json::array();
    for (const auto& p : r) {
      const auto [e, n] = geo.to_map(p[0], p[1]);  // a rotation: orientation (right-hand rule) is kept
      a.push_back(json::array({tidy(e), tidy(n)}));
    }
    return a;
  };
  json geometry = nullptr;  // RFC 7946 3.2: an unlocated Feature has a null geometry
  if (!polys.empty()) {
    json coords = json::array();
    for (const auto& p : polys) {
      json rings = json::array({ring_json(p.outer)});
      for (const auto& h : p.holes) rings.push_back(ring_json(h));
      coords.push_back(std::move(rings));
    }
    geometry = {{"type", "MultiPolygon"}, {"coordinates", std::move(coords)}};
  }
  std::string crs = "local";
  if (geo.enabled) crs = geo.epsg > 0 ? "EPSG:" + std::to_string(geo.epsg) : "unknown";
  json props = {{"area_m2", static_cast<double>(cells) * t.cell * t.cell},
                {"volume_m3", volume},
                {"threshold_m", threshold},
                {"max_thickness_m", max_t},
                {"cell_m", t.cell},
                {"cells", cells},
                {"crs", crs}};
  if (extra_properties.is_object()) props.update(extra_properties);
  json feature = {{"type", "Feature"}, {"geometry", std::move(geometry)}, {"properties", std::move(props)}};
  json fc = {{"type", "FeatureCollection"}, {"features", json::array({std::move(feature)})}};
  // Not RFC 7946 (which fixes WGS84) but what GDAL writes and reads for projected GeoJSON; QGIS picks it up.
  if (geo.enabled && geo.epsg > 0)
    fc["crs"] = {{"type", "name"}, {"properties", {{"name", "urn:ogc:def:crs:EPSG::" + std::to_string(geo.epsg)}}}};
  return fc;
}

}  // namespace snowsph
