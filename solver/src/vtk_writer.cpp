#include "snowsph/vtk_writer.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace snowsph {
namespace {

// Values pass to the file through a buffer of this many, so that a frame costs a few hundred kB of memory
// whatever its size (a whole-frame copy was ~100 B per particle at 10^6, above the step's own peak).
constexpr std::size_t kChunk = 1 << 16;

// One appended array: its name and VTK type, and its length in values (components included).
struct ArrayHead {
  const char* name;
  const char* type;
  int components;
  std::size_t bytes;
};

// Writes one appended block: the UInt64 byte count, then value(k) for k < count, as T.
template <class T, class F>
void blob(std::ofstream& out, std::size_t count, F value) {
  const std::uint64_t len = count * sizeof(T);
  out.write(reinterpret_cast<const char*>(&len), sizeof len);
  std::vector<T> buf(std::min(count, kChunk));
  for (std::size_t k0 = 0; k0 < count; k0 += kChunk) {
    const std::size_t m = std::min(kChunk, count - k0);
    for (std::size_t q = 0; q < m; ++q) buf[q] = value(k0 + q);
    out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(m * sizeof(T)));
  }
}

void commit(const std::filesystem::path& tmp, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + ": " + ec.message());
}

}  // namespace

void write_vtp(const std::filesystem::path& file, const Particles& P, const std::vector<double>& pressure,
               ParticleGroup which) {
  write_vtp(file, P, [&](std::size_t i) { return i < pressure.size() ? pressure[i] : 0.0; }, which);
}

void write_vtp(const std::filesystem::path& file, const Particles& P, const ParticleField& pressure,
               ParticleGroup which) {
  const std::size_t n = GroupWalk{P, which}.count();
  // The header announces each block's offset, so the sizes come first; the blocks below follow this order.
  const ArrayHead point_data[] = {{"velocity", "Float32", 3, 3 * n * sizeof(float)},
                                  {"density", "Float32", 1, n * sizeof(float)},
                                  {"pressure", "Float32", 1, n * sizeof(float)},
                                  {"kind", "UInt8", 1, n * sizeof(std::uint8_t)},
                                  {"id", "UInt32", 1, n * sizeof(std::uint32_t)}};
  const ArrayHead points{"Points", "Float32", 3, 3 * n * sizeof(float)};
  const ArrayHead connectivity{"connectivity", "Int64", 1, n * sizeof(std::int64_t)};
  const ArrayHead offsets{"offsets", "Int64", 1, n * sizeof(std::int64_t)};

  std::ostringstream xml;
  std::uint64_t offset = 0;
  auto data_array = [&](const ArrayHead& a) {
    xml << "        <DataArray type=\"" << a.type << "\" Name=\"" << a.name << "\" NumberOfComponents=\""
        << a.components << "\" format=\"appended\" offset=\"" << offset << "\"/>\n";
    offset += sizeof(std::uint64_t) + a.bytes;
  };
  xml << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      << "  <PolyData>\n"
      << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
      << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
      << "      <PointData Scalars=\"density\" Vectors=\"velocity\">\n";
  for (const auto& a : point_data) data_array(a);
  xml << "      </PointData>\n      <Points>\n";
  data_array(points);
  xml << "      </Points>\n      <Verts>\n";
  data_array(connectivity);
  data_array(offsets);
  xml << "      </Verts>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";

  const auto tmp = std::filesystem::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    const std::string head = xml.str();
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    // Each array walks the selection afresh; blob() asks for its values in order (a vector's components
    // one after the other, so its particle advances every third value).
    const auto per_particle = [&](auto field) {
      return [&, field, pick = GroupWalk{P, which}](std::size_t) mutable { return field(pick.next()); };
    };
    const auto per_component = [&](const std::vector<Vec3>& a) {
      return [&a, pick = GroupWalk{P, which}, i = std::size_t{0}](std::size_t k) mutable {
        if (k % 3 == 0) i = pick.next();
        return static_cast<float>(a[i][static_cast<int>(k % 3)]);
      };
    };
    blob<float>(out, 3 * n, per_component(P.v));
    blob<float>(out, n, per_particle([&](std::size_t i) { return static_cast<float>(P.rho[i]); }));
    blob<float>(out, n, per_particle([&](std::size_t i) { return pressure ? static_cast<float>(pressure(i)) : 0.0f; }));
    blob<std::uint8_t>(out, n, per_particle([&](std::size_t i) { return static_cast<std::uint8_t>(P.kind[i]); }));
    blob<std::uint32_t>(out, n, per_particle([&](std::size_t i) { return P.id[i]; }));
    blob<float>(out, 3 * n, per_component(P.x));
    blob<std::int64_t>(out, n, [](std::size_t i) { return static_cast<std::int64_t>(i); });
    blob<std::int64_t>(out, n, [](std::size_t i) { return static_cast<std::int64_t>(i + 1); });
    out << "\n  </AppendedData>\n</VTKFile>\n";
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
  }
  commit(tmp, file);
}

void write_pvd(const std::filesystem::path& file, const std::vector<std::pair<double, std::string>>& entries,
               const std::string& static_part) {
  const auto tmp = std::filesystem::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out.precision(10);
    out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
        << "  <Collection>\n";
    for (const auto& [t, name] : entries) {
      out << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << name << "\"/>\n";
      if (!static_part.empty())
        out << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"1\" file=\"" << static_part << "\"/>\n";
    }
    out << "  </Collection>\n</VTKFile>\n";
  }
  commit(tmp, file);
}

}  // namespace snowsph
