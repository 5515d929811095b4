# The SPH library. Two targets so that the numerical core never sees JSON:
#   snowsph_core  - particles, kernel, neighbour search, physics, time stepping, geometry, VTK output
#   snowsph_io    - the scene file: JSON -> validated typed Scene (the one place JSON is parsed)
add_library(snowsph_core STATIC
  src/neighbor_search.cpp
  src/geometry.cpp
  src/simulation.cpp
  src/vtk_writer.cpp
  src/metrics.cpp
  src/run.cpp
  src/implicit_viscosity.cpp
)
target_include_directories(snowsph_core PUBLIC include)
target_link_libraries(snowsph_core PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen)

add_library(snowsph_io STATIC
  src/params.cpp
  src/scene_json.cpp
  src/summary_json.cpp
)
target_link_libraries(snowsph_io PUBLIC snowsph_core nlohmann_json::nlohmann_json)
