# The SPH library. Two targets so that the numerical core never sees JSON:
#   snowsph_core  - particles, kernel, neighbour search, physics, time stepping, geometry, VTK output
#   snowsph_io    - files in and out: the scene file (JSON -> validated typed Scene, the one place JSON is
#                   parsed), summary.json, the mapping outputs, and the run driver that writes them
add_library(snowsph_core STATIC
  src/neighbor_search.cpp
  src/cell_scan.cpp
  src/geometry.cpp
  src/simulation.cpp
  src/viscous_step.cpp
  src/rates.cpp
  src/rates_fused.cpp
  src/vtk_writer.cpp
  src/metrics.cpp
  src/implicit_viscosity.cpp
  src/implicit_viscosity_ic.cpp
  src/flume.cpp
  src/avalanche.cpp
  src/snapshot_writer.cpp
  src/stability_monitor.cpp
)
target_include_directories(snowsph_core PUBLIC include)
target_link_libraries(snowsph_core PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen)
# snapshots.h5 (snapshot_writer.cpp): HDF5's C library, the serial build on Debian 12 (libhdf5-dev 1.10).
# Through pkg-config (hdf5.pc) rather than FindHDF5, which needs the C language enabled; GLOBAL so that the
# tests, which reopen the file with the C API, can link the same target.
pkg_check_modules(SNOWSPH_HDF5 REQUIRED IMPORTED_TARGET GLOBAL hdf5)
target_link_libraries(snowsph_core PRIVATE PkgConfig::SNOWSPH_HDF5)

add_library(snowsph_io STATIC
  src/params.cpp
  src/scene_json.cpp
  src/scene_json_flume.cpp
  src/summary_json.cpp
  src/map_outputs.cpp
  src/run.cpp
  src/verification.cpp
  src/error_estimate.cpp
)
target_link_libraries(snowsph_io PUBLIC snowsph_core nlohmann_json::nlohmann_json)
