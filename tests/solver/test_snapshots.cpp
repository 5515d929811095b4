// snapshots.h5: three frames written by SnapshotWriter, reopened with the plain HDF5 C API (as ParaView's
// H5Part reader or h5py would), and the crash rule: no file under the final name without close().
#include <gtest/gtest.h>
#include <hdf5.h>

#include <unistd.h>

#include <fstream>
#include <string>

#include "snowsph/snapshot_writer.hpp"

#include "scene_fixture.hpp"

using namespace snowsph;

namespace {

using test::temp_dir;

// 4 fluid + 3 boundary particles whose values encode (frame, particle) so any mix-up shows.
Particles make_particles(int frame) {
  Particles p;
  for (int i = 0; i < 7; ++i) {
    const Kind k = i < 4 ? Kind::Fluid : (i < 6 ? Kind::Wall : Kind::Obstacle);
    const double f = frame, q = i;
    const Vec3 x{q + 0.1 * f, 2 * q, -q}, v = k == Kind::Fluid ? Vec3{f, q, f + q} : Vec3{};
    p.add(x, v, 320.0 + q + 10 * f, 0.1, k);
  }
  p.id = {10, 11, 12, 13, 20, 21, 22};
  return p;
}
std::vector<double> pressure_of(const Particles& p, int frame) {
  std::vector<double> out;
  for (std::size_t i = 0; i < p.size(); ++i) out.push_back(1000.0 * frame + i);
  return out;
}

double read_double_attr(hid_t obj, const char* name) {
  double v = -1;
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  EXPECT_GE(a, 0) << name;
  if (a < 0) return v;
  EXPECT_GE(H5Aread(a, H5T_NATIVE_DOUBLE, &v), 0);
  H5Aclose(a);
  return v;
}
std::string read_string_attr(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  EXPECT_GE(a, 0) << name;
  if (a < 0) return {};
  const hid_t t = H5Aget_type(a);
  EXPECT_EQ(H5Tis_variable_str(t), 1);
  char* s = nullptr;
  EXPECT_GE(H5Aread(a, t, &s), 0);
  std::string out = s ? s : "";
  const hid_t space = H5Aget_space(a);
  H5Dvlen_reclaim(t, space, H5P_DEFAULT, &s);
  H5Sclose(space);
  H5Tclose(t);
  H5Aclose(a);
  return out;
}
std::vector<double> read_doubles(hid_t g, const char* name) {
  const hid_t d = H5Dopen2(g, name, H5P_DEFAULT);
  EXPECT_GE(d, 0) << name;
  if (d < 0) return {};
  const hid_t s = H5Dget_space(d);
  std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
  if (!v.empty()) {
    EXPECT_GE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  }
  H5Sclose(s);
  H5Dclose(d);
  return v;
}

}  // namespace

TEST(Snapshot, ThreeFramesReopenWithTheHdf5CApi) {
  const auto dir = temp_dir("h5");
  const auto file = dir / "snapshots.h5";
  const std::string scene = R"({"name":"dambreak-2d","end_time":0.05})";
  {
    SnapshotWriter w(file, scene, 3);
    EXPECT_TRUE(std::filesystem::exists(dir / "snapshots.h5.partial"));
    for (int f = 0; f < 3; ++f) {
      const Particles p = make_particles(f);
      std::vector<double> mu(p.size(), 0.5 * f);
      w.append(0.1 * f, p, pressure_of(p, f), f == 1 ? std::vector<double>{} : mu);
    }
    EXPECT_EQ(w.frames(), 3u);
    EXPECT_FALSE(std::filesystem::exists(file)) << "final name appears only on close()";
    w.close();
    w.close();  // idempotent
  }
  ASSERT_TRUE(std::filesystem::exists(file));
  EXPECT_FALSE(std::filesystem::exists(dir / "snapshots.h5.partial"));

  const hid_t fid = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(fid, 0);
  EXPECT_EQ(read_string_attr(fid, "scene"), scene);
  EXPECT_EQ(read_string_attr(fid, "format"), "H5Part");
  EXPECT_EQ(read_string_attr(fid, "time_unit"), "s");
  {
    int dim = 0;
    const hid_t a = H5Aopen(fid, "dimension", H5P_DEFAULT);
    ASSERT_GE(a, 0);
    H5Aread(a, H5T_NATIVE_INT, &dim);
    H5Aclose(a);
    EXPECT_EQ(dim, 3);
  }
  H5G_info_t info;
  ASSERT_GE(H5Gget_info(fid, &info), 0);
  EXPECT_EQ(info.nlinks, 4u);  // Step#0..2 + Boundary
  for (int f = 0; f < 3; ++f) {
    const std::string name = "Step#" + std::to_string(f);
    const hid_t g = H5Gopen2(fid, name.c_str(), H5P_DEFAULT);
    ASSERT_GE(g, 0) << name;
    EXPECT_DOUBLE_EQ(read_double_attr(g, "Time"), 0.1 * f);
    EXPECT_DOUBLE_EQ(read_double_attr(g, "TimeValue"), 0.1 * f);
    // Steps hold the 4 fluid particles; boundary is in /Boundary.
    const auto x = read_doubles(g, "x"), vz = read_doubles(g, "vz"), rho = read_doubles(g, "rho"),
               p = read_doubles(g, "p");
    ASSERT_EQ(x.size(), 4u);
    ASSERT_EQ(vz.size(), 4u);
    ASSERT_EQ(p.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      EXPECT_DOUBLE_EQ(x[i], i + 0.1 * f);
      EXPECT_DOUBLE_EQ(vz[i], f + i);
      EXPECT_DOUBLE_EQ(rho[i], 320.0 + i + 10 * f);
      EXPECT_DOUBLE_EQ(p[i], 1000.0 * f + i);
    }
    EXPECT_EQ(H5Lexists(g, "mu_eq", H5P_DEFAULT) > 0, f != 1) << "mu_eq only when given";
    {
      const hid_t d = H5Dopen2(g, "x", H5P_DEFAULT);
      EXPECT_EQ(read_string_attr(d, "units"), "m");
      H5Dclose(d);
    }
    H5Gclose(g);
  }
  const hid_t b = H5Gopen2(fid, "Boundary", H5P_DEFAULT);
  ASSERT_GE(b, 0);
  const auto by = read_doubles(b, "y");
  ASSERT_EQ(by.size(), 3u);
  EXPECT_DOUBLE_EQ(by[0], 8.0);
  H5Gclose(b);
  H5Fclose(fid);

  // The library's own readers agree.
  EXPECT_EQ(count_snapshot_frames(file), 3u);
  const SnapshotFrame fr = read_snapshot_frame(file, 2);
  EXPECT_DOUBLE_EQ(fr.time_s, 0.2);
  ASSERT_EQ(fr.x.size(), 4u);
  EXPECT_DOUBLE_EQ(fr.x[3].x, 3.2);
  EXPECT_DOUBLE_EQ(fr.x[3].y, 6.0);
  EXPECT_DOUBLE_EQ(fr.v[1].y, 1.0);
  EXPECT_EQ(fr.id, (std::vector<std::uint32_t>{10, 11, 12, 13}));
  EXPECT_EQ(fr.kind, (std::vector<std::uint8_t>(4, 0)));
  EXPECT_EQ(fr.mu_eq, std::vector<double>(4, 1.0));
  EXPECT_TRUE(read_snapshot_frame(file, 1).mu_eq.empty());
  EXPECT_EQ(read_snapshot_positions(file, 0).size(), 4u);
  EXPECT_THROW(read_snapshot_frame(file, 3), std::runtime_error);
}

// A frame larger than the writer's buffer (65,536 values) goes out in pieces, pulled value by value; fluid and
// boundary interleave, so the fluid-only step and the boundary group each walk the particles across pieces.
// Every value encodes its particle, exactly (no rounding, no FMA contraction): a piece written at the wrong
// offset, or a skipped particle, shows.
TEST(Snapshot, FramesLargerThanTheWriteBufferGoOutWhole) {
  const auto dir = temp_dir("h5-big");
  const auto file = dir / "snapshots.h5";
  const std::size_t n = 150001;  // 2 full pieces of fluid and a part, about 1 of boundary
  Particles p;
  for (std::size_t i = 0; i < n; ++i) {
    const double q = static_cast<double>(i);
    p.add({q, 2 * q, 3 * q}, {-q, 0.5 * q, q / 1024}, 1000 + q / 1024, 0.1, i % 3 == 2 ? Kind::Wall : Kind::Fluid);
  }
  {
    SnapshotWriter w(file, "{}", 3);
    w.append(0.5, p, [](std::size_t i) { return 7.0 * static_cast<double>(i); },
             [](std::size_t i) { return 0.25 * static_cast<double>(i); });
    w.close();
  }
  const SnapshotFrame fr = read_snapshot_frame(file, 0);
  ASSERT_EQ(fr.id.size(), 100001u);
  ASSERT_EQ(fr.x.size(), fr.id.size());
  ASSERT_EQ(fr.p.size(), fr.id.size());
  ASSERT_EQ(fr.mu_eq.size(), fr.id.size());
  std::size_t bad = 0;
  for (std::size_t k = 0; k < fr.id.size(); ++k) {
    const std::size_t i = fr.id[k];  // ids are the particle indices here
    const double q = static_cast<double>(i);
    bad += i % 3 == 2 || (k > 0 && fr.id[k] <= fr.id[k - 1]) || fr.kind[k] != 0 || fr.x[k].x != q ||
           fr.x[k].z != 3 * q || fr.v[k].y != 0.5 * q || fr.rho[k] != 1000 + q / 1024 || fr.p[k] != 7.0 * q ||
           fr.mu_eq[k] != 0.25 * q;
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(fr.id.back(), n - 1);
  const hid_t fid = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(fid, 0);
  const hid_t b = H5Gopen2(fid, "Boundary", H5P_DEFAULT);
  ASSERT_GE(b, 0);
  const std::vector<double> by = read_doubles(b, "y");
  ASSERT_EQ(by.size(), 50000u);
  for (std::size_t k = 0; k < by.size(); ++k) bad += by[k] != 2.0 * static_cast<double>(3 * k + 2);
  EXPECT_EQ(bad, 0u);
  H5Gclose(b);
  H5Fclose(fid);
}

TEST(Snapshot, BoundaryEveryFrameWritesAllParticlesWithKind) {
  const auto dir = temp_dir("h5all");
  const auto file = dir / "s.h5";
  SnapshotWriter w(file, "{}", 2, SnapshotOptions{true});
  const Particles p = make_particles(0);
  w.append(0.0, p, std::vector<double>{}, std::vector<double>{});
  w.close();
  const SnapshotFrame fr = read_snapshot_frame(file, 0);
  ASSERT_EQ(fr.x.size(), 7u);
  EXPECT_EQ(fr.kind, (std::vector<std::uint8_t>{0, 0, 0, 0, 1, 1, 2}));
  EXPECT_EQ(fr.id[6], 22u);
  EXPECT_TRUE(fr.p.empty());
  const hid_t fid = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(fid, 0);
  EXPECT_EQ(H5Lexists(fid, "Boundary", H5P_DEFAULT), 0);
  H5Fclose(fid);
}

TEST(Snapshot, DestroyedWithoutCloseLeavesNoFinalFile) {
  const auto dir = temp_dir("h5crash");
  const auto file = dir / "snapshots.h5";
  {
    std::ofstream(file) << "stale result of an earlier run";
    SnapshotWriter w(file, "{}", 3);
    EXPECT_FALSE(std::filesystem::exists(file)) << "a stale final file is removed when the writer opens";
    const Particles p = make_particles(0);
    w.append(0.0, p, pressure_of(p, 0), {});
    w.append(0.1, p, pressure_of(p, 1), {});
  }  // e.g. an exception unwinding the run
  EXPECT_FALSE(std::filesystem::exists(file));
  ASSERT_TRUE(std::filesystem::exists(dir / "snapshots.h5.partial"));
  // Frames were flushed: the partial file of the interrupted run is readable.
  EXPECT_EQ(count_snapshot_frames(dir / "snapshots.h5.partial"), 2u);
}

TEST(Snapshot, BadInputsThrow) {
  const auto dir = temp_dir("h5bad");
  SnapshotWriter w(dir / "s.h5", "{}", 3);
  const Particles p = make_particles(0);
  EXPECT_THROW(w.append(0.0, p, std::vector<double>(3, 0.0), {}), std::invalid_argument);
  EXPECT_THROW(w.append(0.0, p, {}, std::vector<double>(2, 0.0)), std::invalid_argument);
  w.close();
  EXPECT_THROW(w.append(0.0, p, std::vector<double>{}, std::vector<double>{}), std::logic_error);
  EXPECT_THROW(count_snapshot_frames(dir / "missing.h5"), std::runtime_error);
  EXPECT_THROW(SnapshotWriter(dir / "no-such-dir" / "s.h5", "{}", 3), std::runtime_error);
}
