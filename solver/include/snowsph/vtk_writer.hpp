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

// pressure(i), Pa (an empty function writes zeros); the vector form takes pressure[i] (0 past its end).
void write_vtp(const std::filesystem::path& file, const Particles& P, const ParticleField& pressure);
void write_vtp(const std::filesystem::path& file, const Particles& P, const std::vector<double>& pressure);

// entries: (time in s, file name relative to the .pvd's folder).
void write_pvd(const std::filesystem::path& file, const std::vector<std::pair<double, std::string>>& entries);

}  // namespace snowsph
