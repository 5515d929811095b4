// VTK XML PolyData (.vtp) frames with raw binary appended data, and the .pvd collection that makes them a
// time series in ParaView. Point arrays: velocity (m/s), density (kg/m^3), pressure (Pa), kind (0 fluid,
// 1 wall, 2 obstacle), id. Files are written under a temporary name and renamed, so a reader never sees half
// a frame.
#pragma once
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "snowsph/particles.hpp"

namespace snowsph {

// The particles of group `which`, in index order (a run writes the boundary once and its frames hold the
// fluid); pressure(i), Pa (an empty function writes zeros); the vector form takes pressure[i] (0 past its end).
void write_vtp(const std::filesystem::path& file, const Particles& P, const ParticleField& pressure,
               ParticleGroup which = ParticleGroup::All);
void write_vtp(const std::filesystem::path& file, const Particles& P, const std::vector<double>& pressure,
               ParticleGroup which = ParticleGroup::All);

// entries: (time in s, file name relative to the .pvd's folder), as part 0 of each time step. A non-empty
// static_part (the boundary written once) is listed as part 1 of every time step, so ParaView shows it
// beside each frame (a multiblock of two).
void write_pvd(const std::filesystem::path& file, const std::vector<std::pair<double, std::string>>& entries,
               const std::string& static_part = "");

}  // namespace snowsph
