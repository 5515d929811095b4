#include "snowsph/vtk_writer.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace snowsph {
namespace {

struct Array {
  std::string name, type;
  int components;
  std::vector<char> bytes;
};

template <class T>
Array make_array(std::string name, std::string type, int components, const std::vector<T>& data) {
  Array a{std::move(name), std::move(type), components, {}};
  a.bytes.resize(data.size() * sizeof(T));
  std::memcpy(a.bytes.data(), data.data(), a.bytes.size());
  return a;
}

void commit(const std::filesystem::path& tmp, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + ": " + ec.message());
}

}  // namespace

void write_vtp(const std::filesystem::path& file, const Particles& P, const std::vector<double>& pressure) {
  const std::size_t n = P.size();
  std::vector<float> pts(3 * n), vel(3 * n), rho(n), prs(n);
  std::vector<std::uint8_t> kind(n);
  std::vector<std::int64_t> conn(n), offs(n);
  std::vector<std::uint32_t> id(P.id.begin(), P.id.end());
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) { pts[3 * i + a] = static_cast<float>(P.x[i][a]); vel[3 * i + a] = static_cast<float>(P.v[i][a]); }
    rho[i] = static_cast<float>(P.rho[i]);
    prs[i] = i < pressure.size() ? static_cast<float>(pressure[i]) : 0.0f;
    kind[i] = static_cast<std::uint8_t>(P.kind[i]);
    conn[i] = static_cast<std::int64_t>(i);
    offs[i] = static_cast<std::int64_t>(i + 1);
  }
  std::vector<Array> point_data;
  point_data.push_back(make_array("velocity", "Float32", 3, vel));
  point_data.push_back(make_array("density", "Float32", 1, rho));
  point_data.push_back(make_array("pressure", "Float32", 1, prs));
  point_data.push_back(make_array("kind", "UInt8", 1, kind));
  point_data.push_back(make_array("id", "UInt32", 1, id));
  const Array points = make_array("Points", "Float32", 3, pts);
  const Array connectivity = make_array("connectivity", "Int64", 1, conn);
  const Array offsets = make_array("offsets", "Int64", 1, offs);

  std::ostringstream xml;
  std::uint64_t offset = 0;
  auto data_array = [&](const Array& a) {
    xml << "        <DataArray type=\"" << a.type << "\" Name=\"" << a.name << "\" NumberOfComponents=\""
        << a.components << "\" format=\"appended\" offset=\"" << offset << "\"/>\n";
    offset += sizeof(std::uint64_t) + a.bytes.size();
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
    auto blob = [&](const Array& a) {
      const std::uint64_t len = a.bytes.size();
      out.write(reinterpret_cast<const char*>(&len), sizeof len);
      out.write(a.bytes.data(), static_cast<std::streamsize>(a.bytes.size()));
    };
    for (const auto& a : point_data) blob(a);
    blob(points);
    blob(connectivity);
    blob(offsets);
    out << "\n  </AppendedData>\n</VTKFile>\n";
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
  }
  commit(tmp, file);
}

void write_pvd(const std::filesystem::path& file, const std::vector<std::pair<double, std::string>>& entries) {
  const auto tmp = std::filesystem::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out.precision(10);
    out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
        << "  <Collection>\n";
    for (const auto& [t, name] : entries)
      out << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << name << "\"/>\n";
    out << "  </Collection>\n</VTKFile>\n";
  }
  commit(tmp, file);
}

}  // namespace snowsph
