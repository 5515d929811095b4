// Mapping outputs of a run (docs/output-format.md): plan-view grids as ESRI ASCII rasters (deposit.asc,
// peak_velocity.asc) and the deposit footprint as GeoJSON (deposit.geojson), in local metres or, with a
// georeference, in the scene's projected map CRS. Every file is written under a temporary name and renamed.
#pragma once
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "snowsph/plan_grid.hpp"

namespace snowsph {

// ESRI ASCII grid (ncols, nrows, xllcorner, yllcorner, cellsize, NODATA_value; rows north to south).
// Without a georeference the raster is the local grid in local metres (x = "east", y = "north").
// With one whose azimuth is a multiple of 90 deg the cells map one to one (rows/columns rotated or
// flipped); otherwise the grid is resampled (nearest cell: the local cell holding each map cell's centre)
// onto a map-aligned grid of the same cell size covering the rotated extent, with nodata outside it.
// Non-finite values are written as nodata.
void write_esri_ascii(const std::filesystem::path& file, const PlanGrid& grid, const Georeference& geo,
                      double nodata = -9999);

// The map-aligned raster that write_esri_ascii writes, before formatting (for tests and other writers).
// value has nrows*ncols entries, row 0 = southernmost row (the file reverses it).
struct MapRaster {
  double xll = 0, yll = 0, cell = 0;
  int ncols = 0, nrows = 0;
  std::vector<double> value;  // NaN where there is no data
};
MapRaster to_map_raster(const PlanGrid& grid, const Georeference& geo);

// A polygon traced along cell edges: an outer ring (counter-clockwise) and holes (clockwise), each ring
// closed (first point == last point), collinear vertices removed. Coordinates in local metres.
using Ring = std::vector<std::array<double, 2>>;
struct Polygon {
  Ring outer;
  std::vector<Ring> holes;
};

// Shoelace area, positive for a counter-clockwise ring.
double ring_signed_area(const Ring& ring);

// The union of the cells whose value exceeds threshold (non-finite values never do), as polygons.
// Cells are 4-connected: two cells that share only a corner are separate polygons that touch at that
// point (valid OGC/GeoJSON MultiPolygon parts), and a hole may touch its outer ring or another hole at
// a single point. The total area (outer minus holes) equals count*cell^2 exactly, up to rounding.
std::vector<Polygon> footprint_polygons(const PlanGrid& grid, double threshold);

// deposit.geojson: an RFC 7946 FeatureCollection holding one Feature, geometry a MultiPolygon of the
// footprint (right-hand rule: outer rings counter-clockwise, holes clockwise) or null when no cell exceeds
// the threshold. properties: area_m2, volume_m3 (sum of thickness*cell^2 over footprint cells),
// threshold_m, max_thickness_m (largest finite thickness in the grid, 0 if none), cell_m, cells, crs
// ("local", "EPSG:<code>" or "unknown" for a georeference without a code), then extra_properties (which
// override computed keys of the same name). With a georeference and an EPSG code a top-level "crs" member
// names it (GDAL's convention for non-WGS84 GeoJSON); coordinates are then projected map metres.
nlohmann::json deposit_geojson(const PlanGrid& thickness, double threshold, const Georeference& geo,
                               const nlohmann::json& extra_properties = nlohmann::json::object());

// Writes text to file via a temporary name and a rename, so a reader never sees half a file.
void write_text_file_atomically(const std::filesystem::path& file, const std::string& text);

}  // namespace snowsph
