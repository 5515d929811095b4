find_package(GTest REQUIRED)
include(GoogleTest)

# Solver tests. SNOWSPH_TEST_DATA points at tests/data (reference tables copied from ../shared/reference).
add_executable(test_solver
  solver/test_kernel.cpp
  solver/test_neighbor_search.cpp
  solver/test_scene_json.cpp
)
target_link_libraries(test_solver PRIVATE snowsph_io GTest::gtest_main)
target_compile_definitions(test_solver PRIVATE SNOWSPH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                               SNOWSPH_SCENES="${PROJECT_SOURCE_DIR}/scenes")
gtest_discover_tests(test_solver DISCOVERY_TIMEOUT 60)
