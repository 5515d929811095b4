// snapshots.h5: every output frame of a run in one HDF5 file, in the H5Part layout so that ParaView's and
// VisIt's H5Part readers and h5py open it (docs/output-format.md):
//   /                 attributes: format "H5Part", snowsph_format "snowsph-snapshots", snowsph_format_version,
//                     dimension, scene (the scene JSON text), time_unit "s", boundary_in_steps
//   /Step#<n>         attributes Time and TimeValue (s, double; ParaView reads TimeValue), Step (n);
//                     1-D datasets x y z (m), vx vy vz (m/s), rho (kg/m^3), p (Pa), mu_eq (Pa s, only when
//                     the material reports it), kind (uint8: 0 fluid, 1 wall, 2 obstacle), id (uint32);
//                     each dataset has a "units" string attribute
//   /Boundary         the boundary particles once (x y z kind id), written with the first frame, unless the
//                     writer was asked to repeat them in every step
// The boundary does not move, and at the paper resolution it is ~7x the snow particles, so repeating it in
// every frame would make the file ~8x larger for nothing; the steps hold the snow (kind 0) only by default.
//
// The file is written as <file>.partial and renamed to <file> by close(): a crashed or killed run never
// leaves a truncated file under the final name. Each frame is flushed, so the .partial of a crashed run
// still holds the frames written before the crash. A stale <file> from an earlier run is removed when the
// writer opens, so the folder never pairs new results with old snapshots.
//
// All HDF5 calls of this module are serialised by one mutex: writers in several service worker threads are
// safe whether or not the HDF5 library was built thread-safe.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "snowsph/particles.hpp"

namespace snowsph {

struct SnapshotOptions {
  bool boundary_every_frame = false;  // true: every step holds all particles (fluid and boundary)
};

class SnapshotWriter {
 public:
  SnapshotWriter(const std::filesystem::path& file, const std::string& scene_json, int dim,
                 SnapshotOptions options = {});
  ~SnapshotWriter();  // closes the HDF5 handles, leaves the .partial file (no rename)
  SnapshotWriter(const SnapshotWriter&) = delete;
  SnapshotWriter& operator=(const SnapshotWriter&) = delete;

  // pressure_Pa: one value per particle, or empty (no p dataset); mu_eq_Pa_s likewise.
  void append(double time_s, const Particles& p, const std::vector<double>& pressure_Pa,
              const std::vector<double>& mu_eq_Pa_s);
  // The same with the values pulled as they are written, pressure_Pa(i) and mu_eq_Pa_s(i) (an empty function:
  // no dataset), so that a frame makes no copy per particle (run_scene()).
  void append(double time_s, const Particles& p, const ParticleField& pressure_Pa, const ParticleField& mu_eq_Pa_s);
  // Closes the file and renames <file>.partial to <file>. Idempotent.
  void close();
  std::size_t frames() const { return frames_; }
  const std::filesystem::path& partial_path() const { return partial_; }
  const std::filesystem::path& final_path() const { return final_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path final_, partial_;
  SnapshotOptions options_;
  std::size_t frames_ = 0;
  bool boundary_written_ = false;
};

// Readers, for tests and the service. They throw std::runtime_error on a missing or malformed file.
std::size_t count_snapshot_frames(const std::filesystem::path& file);

struct SnapshotFrame {
  double time_s = 0;
  std::vector<Vec3> x, v;
  std::vector<double> rho, p, mu_eq;  // p / mu_eq empty when the step has no such dataset
  std::vector<std::uint8_t> kind;
  std::vector<std::uint32_t> id;
};
SnapshotFrame read_snapshot_frame(const std::filesystem::path& file, std::size_t step);
std::vector<Vec3> read_snapshot_positions(const std::filesystem::path& file, std::size_t step);

}  // namespace snowsph
