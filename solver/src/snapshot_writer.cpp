#include "snowsph/snapshot_writer.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace snowsph {
namespace {

// One owner per hid_t, closed with the function that matches its kind (H5Fclose, H5Gclose, ...).
class H5Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Handle() = default;
  H5Handle(hid_t id, Closer closer, const std::string& what) : id_(id), closer_(closer) {
    if (id_ < 0) throw std::runtime_error("HDF5: " + what);
  }
  H5Handle(H5Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  H5Handle& operator=(H5Handle&& o) noexcept {
    if (this != &o) { reset(); id_ = std::exchange(o.id_, H5I_INVALID_HID); closer_ = o.closer_; }
    return *this;
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  ~H5Handle() { reset(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  // Returns the close status so that close() can report a failed final write; the destructor ignores it.
  herr_t reset() {
    herr_t s = 0;
    if (id_ >= 0 && closer_) s = closer_(id_);
    id_ = H5I_INVALID_HID;
    return s;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

void check(herr_t s, const std::string& what) {
  if (s < 0) throw std::runtime_error("HDF5: " + what);
}

// Serialises HDF5 use across threads and silences HDF5's own error printing (we throw with a message
// instead); the previous error handler is restored on exit.
std::recursive_mutex& h5_mutex() {
  static std::recursive_mutex m;
  return m;
}
struct H5Scope {
  std::lock_guard<std::recursive_mutex> lock{h5_mutex()};
  H5E_auto2_t func = nullptr;
  void* data = nullptr;
  H5Scope() {
    H5Eget_auto2(H5E_DEFAULT, &func, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~H5Scope() { H5Eset_auto2(H5E_DEFAULT, func, data); }
  H5Scope(const H5Scope&) = delete;
  H5Scope& operator=(const H5Scope&) = delete;
};

// Variable-length UTF-8 strings: no length limit (the scene text lives in the global heap, not in the
// 64 KiB attribute header), and h5py reads them as str.
void string_attr(hid_t obj, const char* name, const std::string& value) {
  H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "string type");
  check(H5Tset_size(type, H5T_VARIABLE), "string size");
  check(H5Tset_cset(type, H5T_CSET_UTF8), "string charset");
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose, "scalar space");
  H5Handle attr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose, std::string("attribute ") + name);
  const char* p = value.c_str();
  check(H5Awrite(attr, type, &p), std::string("write attribute ") + name);
}

template <class T>
void scalar_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, T value) {
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose, "scalar space");
  H5Handle attr(H5Acreate2(obj, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose, std::string("attribute ") + name);
  check(H5Awrite(attr, mem_type, &value), std::string("write attribute ") + name);
}

// A 1-D dataset of value(k) for k < n, written in pieces of at most kChunk values through one small
// buffer: a frame's memory does not grow with its particles (whole columns cost ~80 B per particle). value is
// called once for each k, in increasing order (column() relies on it).
constexpr hsize_t kChunk = 1 << 16;

template <class T, class F>
void dataset(hid_t group, const char* name, hid_t file_type, hid_t mem_type, hsize_t n, F value, const char* units) {
  H5Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose, "dataspace");
  H5Handle ds(H5Dcreate2(group, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose,
              std::string("create dataset ") + name);
  std::vector<T> buf(static_cast<std::size_t>(std::min(n, kChunk)));
  for (hsize_t k0 = 0; k0 < n; k0 += kChunk) {
    const hsize_t m = std::min(kChunk, n - k0);
    for (hsize_t q = 0; q < m; ++q) buf[q] = value(static_cast<std::size_t>(k0 + q));
    H5Handle mem(H5Screate_simple(1, &m, nullptr), H5Sclose, "memory dataspace");
    check(H5Sselect_hyperslab(space, H5S_SELECT_SET, &k0, nullptr, &m, nullptr), std::string("select ") + name);
    check(H5Dwrite(ds, mem_type, mem, space, H5P_DEFAULT, buf.data()), std::string("write ") + name);
  }
  if (units) string_attr(ds, "units", units);
}

// The particles one group holds (particles.hpp), and how many.
struct Selection {
  const Particles& P;
  ParticleGroup group;
  std::size_t count;
  Selection(const Particles& p, ParticleGroup g) : P(p), group(g), count(GroupWalk{p, g}.count()) {}
};

// Dataset `name` of field(i) over the selected particles i, in index order (dataset() asks for its values in
// order).
template <class T, class F>
void column(hid_t g, const char* name, hid_t file_type, hid_t mem_type, const Selection& sel, F field,
            const char* units) {
  GroupWalk walk{sel.P, sel.group};
  dataset<T>(g, name, file_type, mem_type, sel.count, [&](std::size_t) { return field(walk.next()); }, units);
}

void write_positions(hid_t g, const Selection& s) {
  const Particles& P = s.P;
  column<double>(g, "x", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s, [&](std::size_t i) { return P.x[i].x; }, "m");
  column<double>(g, "y", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s, [&](std::size_t i) { return P.x[i].y; }, "m");
  column<double>(g, "z", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s, [&](std::size_t i) { return P.x[i].z; }, "m");
}
void write_ids(hid_t g, const Selection& s) {
  const Particles& P = s.P;
  column<std::uint8_t>(g, "kind", H5T_STD_U8LE, H5T_NATIVE_UINT8, s,
                       [&](std::size_t i) { return static_cast<std::uint8_t>(P.kind[i]); }, nullptr);
  column<std::uint32_t>(g, "id", H5T_STD_U32LE, H5T_NATIVE_UINT32, s, [&](std::size_t i) { return P.id[i]; }, nullptr);
}

}  // namespace

struct SnapshotWriter::Impl {
  H5Handle file;
};

SnapshotWriter::SnapshotWriter(const std::filesystem::path& file, const std::string& scene_json, int dim,
                               SnapshotOptions options)
    : impl_(std::make_unique<Impl>()), final_(file), partial_(file.string() + ".partial"), options_(options) {
  H5Scope scope;
  std::error_code ec;
  std::filesystem::remove(final_, ec);  // a stale result of an earlier run must not outlive a crash of this one
  H5Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "file access list");
  // STRONG: closing the file closes anything still open in it, so close() really releases it before rename.
  check(H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG), "fclose degree");
  impl_->file = H5Handle(H5Fcreate(partial_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose,
                         "cannot create " + partial_.string());
  const hid_t f = impl_->file;
  string_attr(f, "format", "H5Part");
  string_attr(f, "snowsph_format", "snowsph-snapshots");
  scalar_attr<int>(f, "snowsph_format_version", H5T_STD_I32LE, H5T_NATIVE_INT, 1);
  scalar_attr<int>(f, "dimension", H5T_STD_I32LE, H5T_NATIVE_INT, dim);
  string_attr(f, "scene", scene_json);
  string_attr(f, "time_unit", "s");
  string_attr(f, "kind_values", "0 fluid (snow/water), 1 wall, 2 obstacle");
  scalar_attr<int>(f, "boundary_in_steps", H5T_STD_I32LE, H5T_NATIVE_INT, options_.boundary_every_frame ? 1 : 0);
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
}

SnapshotWriter::~SnapshotWriter() {
  H5Scope scope;
  impl_.reset();  // closes the file; the .partial stays as the record of an unfinished run
}

void SnapshotWriter::append(double time_s, const Particles& P, const std::vector<double>& pressure_Pa,
                            const std::vector<double>& mu_eq_Pa_s) {
  if (!impl_ || impl_->file.get() < 0) throw std::logic_error("SnapshotWriter::append after close()");
  if (!pressure_Pa.empty() && pressure_Pa.size() != P.size())
    throw std::invalid_argument("SnapshotWriter::append: pressure has " + std::to_string(pressure_Pa.size()) +
                                " values for " + std::to_string(P.size()) + " particles");
  if (!mu_eq_Pa_s.empty() && mu_eq_Pa_s.size() != P.size())
    throw std::invalid_argument("SnapshotWriter::append: mu_eq has " + std::to_string(mu_eq_Pa_s.size()) +
                                " values for " + std::to_string(P.size()) + " particles");
  ParticleField p, mu;
  if (!pressure_Pa.empty()) p = [&](std::size_t i) { return pressure_Pa[i]; };
  if (!mu_eq_Pa_s.empty()) mu = [&](std::size_t i) { return mu_eq_Pa_s[i]; };
  append(time_s, P, p, mu);
}

void SnapshotWriter::append(double time_s, const Particles& P, const ParticleField& pressure_Pa,
                            const ParticleField& mu_eq_Pa_s) {
  if (!impl_ || impl_->file.get() < 0) throw std::logic_error("SnapshotWriter::append after close()");
  H5Scope scope;
  const hid_t f = impl_->file;
  if (!options_.boundary_every_frame && !boundary_written_) {
    const Selection b(P, ParticleGroup::Boundary);
    H5Handle g(H5Gcreate2(f, "Boundary", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, "group Boundary");
    write_positions(g, b);
    write_ids(g, b);
    boundary_written_ = true;
  }
  const Selection c(P, options_.boundary_every_frame ? ParticleGroup::All : ParticleGroup::Fluid);
  const std::string name = "Step#" + std::to_string(frames_);
  H5Handle g(H5Gcreate2(f, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, "group " + name);
  scalar_attr<double>(g, "Time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, time_s);
  scalar_attr<double>(g, "TimeValue", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, time_s);  // ParaView's H5Part reader
  scalar_attr<long long>(g, "Step", H5T_STD_I64LE, H5T_NATIVE_LLONG, static_cast<long long>(frames_));
  write_positions(g, c);
  const auto f64 = [&](const char* ds, auto field, const char* units) {
    column<double>(g, ds, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, c, field, units);
  };
  f64("vx", [&](std::size_t i) { return P.v[i].x; }, "m/s");
  f64("vy", [&](std::size_t i) { return P.v[i].y; }, "m/s");
  f64("vz", [&](std::size_t i) { return P.v[i].z; }, "m/s");
  f64("rho", [&](std::size_t i) { return P.rho[i]; }, "kg/m^3");
  if (pressure_Pa) f64("p", [&](std::size_t i) { return pressure_Pa(i); }, "Pa");
  if (mu_eq_Pa_s) f64("mu_eq", [&](std::size_t i) { return mu_eq_Pa_s(i); }, "Pa s");
  write_ids(g, c);
  g.reset();
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
  ++frames_;
}

void SnapshotWriter::close() {
  H5Scope scope;
  if (!impl_ || impl_->file.get() < 0) return;
  check(impl_->file.reset(), "close " + partial_.string());
  std::error_code ec;
  std::filesystem::rename(partial_, final_, ec);
  if (ec) throw std::runtime_error("cannot rename " + partial_.string() + ": " + ec.message());
}

// ---------------------------------------------------------------------------------------------------------
// Readers

namespace {

H5Handle open_read(const std::filesystem::path& file) {
  return H5Handle(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "cannot open " + file.string());
}

template <class T>
std::vector<T> read_1d(hid_t group, const char* name, hid_t mem_type) {
  H5Handle ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose, std::string("no dataset ") + name);
  H5Handle space(H5Dget_space(ds), H5Sclose, "dataspace");
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0) throw std::runtime_error(std::string("HDF5: extent of ") + name);
  std::vector<T> out(static_cast<std::size_t>(n));
  if (n > 0) check(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), std::string("read ") + name);
  return out;
}

bool has_link(hid_t group, const char* name) { return H5Lexists(group, name, H5P_DEFAULT) > 0; }

}  // namespace

std::size_t count_snapshot_frames(const std::filesystem::path& file) {
  H5Scope scope;
  const H5Handle f = open_read(file);
  H5G_info_t info;
  check(H5Gget_info(f, &info), "group info");
  std::size_t steps = 0;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    char name[256] = {};
    if (H5Lget_name_by_idx(f, ".", H5_INDEX_NAME, H5_ITER_INC, k, name, sizeof name, H5P_DEFAULT) < 0) continue;
    if (std::string(name).rfind("Step#", 0) == 0) ++steps;
  }
  return steps;
}

SnapshotFrame read_snapshot_frame(const std::filesystem::path& file, std::size_t step) {
  H5Scope scope;
  const H5Handle f = open_read(file);
  const std::string name = "Step#" + std::to_string(step);
  if (!has_link(f, name.c_str())) throw std::runtime_error(file.string() + ": no group " + name);
  const H5Handle g(H5Gopen2(f, name.c_str(), H5P_DEFAULT), H5Gclose, "open " + name);
  SnapshotFrame fr;
  {
    const H5Handle a(H5Aopen(g, "Time", H5P_DEFAULT), H5Aclose, name + ": no Time attribute");
    check(H5Aread(a, H5T_NATIVE_DOUBLE, &fr.time_s), "read Time");
  }
  const auto x = read_1d<double>(g, "x", H5T_NATIVE_DOUBLE), y = read_1d<double>(g, "y", H5T_NATIVE_DOUBLE),
             z = read_1d<double>(g, "z", H5T_NATIVE_DOUBLE), vx = read_1d<double>(g, "vx", H5T_NATIVE_DOUBLE),
             vy = read_1d<double>(g, "vy", H5T_NATIVE_DOUBLE), vz = read_1d<double>(g, "vz", H5T_NATIVE_DOUBLE);
  const std::size_t n = x.size();
  if (y.size() != n || z.size() != n || vx.size() != n || vy.size() != n || vz.size() != n)
    throw std::runtime_error(file.string() + ": " + name + " has datasets of different lengths");
  for (std::size_t i = 0; i < n; ++i) {
    fr.x.push_back({x[i], y[i], z[i]});
    fr.v.push_back({vx[i], vy[i], vz[i]});
  }
  fr.rho = read_1d<double>(g, "rho", H5T_NATIVE_DOUBLE);
  if (has_link(g, "p")) fr.p = read_1d<double>(g, "p", H5T_NATIVE_DOUBLE);
  if (has_link(g, "mu_eq")) fr.mu_eq = read_1d<double>(g, "mu_eq", H5T_NATIVE_DOUBLE);
  fr.kind = read_1d<std::uint8_t>(g, "kind", H5T_NATIVE_UINT8);
  fr.id = read_1d<std::uint32_t>(g, "id", H5T_NATIVE_UINT32);
  return fr;
}

std::vector<Vec3> read_snapshot_positions(const std::filesystem::path& file, std::size_t step) {
  return read_snapshot_frame(file, step).x;
}

}  // namespace snowsph
