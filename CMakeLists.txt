cmake_minimum_required(VERSION 3.25)
project(snowsph LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# "Release with assertions": optimised, but assert() stays live (no -DNDEBUG). The solver's invariants are
# cheap to check and a violated one should stop a run, not corrupt a result.
set(CMAKE_CXX_FLAGS_RELEASE "-O3" CACHE STRING "" FORCE)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
option(SNOWSPH_NATIVE "Tune for the build machine (-march=native); CI builds and runs on the same machine" ON)
add_compile_options(-Wall -Wextra)
# sqrt without errno: no result changes (nothing reads errno), and without it GCC guards every sqrt with a
# branch, which keeps the pair loops (solver/src/rates_fused.cpp) from vectorising.
add_compile_options(-fno-math-errno)
if(SNOWSPH_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PkgConfig REQUIRED)

add_subdirectory(solver)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/store/CMakeLists.txt)
  add_subdirectory(store)
endif()
add_subdirectory(service)

enable_testing()
add_subdirectory(tests)
