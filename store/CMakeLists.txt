# snowsph_store: SQLite persistence of jobs, metrics, time series and artifacts.
# It knows nothing about the solver or HTTP, so it can be built and tested on its own.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
# claim_next() relies on UPDATE ... RETURNING, which SQLite gained in 3.35.
if(SQLITE3_VERSION VERSION_LESS 3.35)
  message(FATAL_ERROR "snowsph_store needs SQLite >= 3.35 (RETURNING); found ${SQLITE3_VERSION}")
endif()
find_package(Threads REQUIRED)

add_library(snowsph_store STATIC
  src/error.cpp
  src/sqlite.cpp
  src/schema.cpp
  src/job_store.cpp
  src/job_store_admin.cpp
  src/sha256.cpp
  src/util.cpp
)
target_include_directories(snowsph_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(snowsph_store PUBLIC cxx_std_17)
set_target_properties(snowsph_store PROPERTIES CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(snowsph_store PRIVATE -Wall -Wextra)
endif()
target_link_libraries(snowsph_store PUBLIC PkgConfig::SQLITE3 Threads::Threads)
