find_package(GTest REQUIRED)
include(GoogleTest)

# Solver tests. SNOWSPH_TEST_DATA points at tests/data (reference tables copied from ../shared/reference).
add_executable(test_solver
  solver/test_kernel.cpp
  solver/test_neighbor_search.cpp
  solver/test_cell_scan.cpp
  solver/test_scene_json.cpp
  solver/test_wcsph.cpp
  solver/test_outputs.cpp
  solver/test_geometry.cpp
  solver/test_viscous.cpp
  solver/test_rheology.cpp
  solver/test_poiseuille.cpp
  solver/test_implicit_viscosity.cpp
  solver/test_map_outputs.cpp
  solver/test_snapshots.cpp
  solver/test_kato.cpp
  solver/test_verification.cpp
  solver/test_stability.cpp
  solver/test_artificial_stress.cpp
  solver/test_partner_loads.cpp
  solver/test_work_split.cpp
)
target_link_libraries(test_solver PRIVATE snowsph_io GTest::gtest_main)
# test_snapshots.cpp reopens snapshots.h5 with the HDF5 C API.
target_link_libraries(test_solver PRIVATE PkgConfig::SNOWSPH_HDF5)
target_compile_definitions(test_solver PRIVATE SNOWSPH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                               SNOWSPH_SCENES="${PROJECT_SOURCE_DIR}/scenes")
# ctest runs two tests at once on two cores, so OpenMP threads must not spin at barriers while the other
# test holds the core (on the loaded machine a small 2-thread run took over twice the CPU time of 1 thread).
gtest_discover_tests(test_solver DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Store tests (SQLite only; no solver, no HTTP).
add_executable(test_store store/test_store.cpp store/test_store_support.cpp)
target_link_libraries(test_store PRIVATE snowsph_store GTest::gtest_main)
gtest_discover_tests(test_store DISCOVERY_TIMEOUT 60)

# The command line: exit codes for good and bad scenes.
add_test(NAME cli.check_valid_scene COMMAND snowsph check ${PROJECT_SOURCE_DIR}/scenes/dambreak-2d.json)
add_test(NAME cli.check_invalid_scene_exits_2
         COMMAND sh -c "echo '{\"dimension\": 4}' > bad.json; $<TARGET_FILE:snowsph> check bad.json; test $? -eq 2")
add_test(NAME cli.run_usage_error_exits_2 COMMAND sh -c "$<TARGET_FILE:snowsph> run; test $? -eq 2")
# Bad option values and an --out that cannot be a directory: exit 2 with the option named, nothing run.
add_test(NAME cli.bad_option_values_exit_2
         COMMAND sh -c "S=$<TARGET_FILE:snowsph>; D=${PROJECT_SOURCE_DIR}/scenes/dambreak-2d.json; touch afile; \
           $S run $D --out afile 2>e1; r1=$?; $S bench --scene $D --end abc 2>e2; r2=$?; $S bench --sections nope 2>e3; r3=$?; \
           $S bench --end 0.1 2>e4; r4=$?; $S run $D --out a --out b 2>e5; r5=$?; $S params --markdown x 2>/dev/null; r6=$?; \
           $S serve --help >h.txt; r7=$?; $S bench --scene $D --sizes 1000 2>e8; r8=$?; \
           test $r8 -eq 2 && grep -q -- '--sizes does not apply' e8 && test $r1 -eq 2 && grep -q -- '--out afile' e1 && test $r2 -eq 2 && grep -q -- '--end must be a number' e2 && \
           test $r3 -eq 2 && grep -q 'unknown section' e3 && test $r4 -eq 2 && grep -q -- '--scene' e4 && \
           test $r5 -eq 2 && grep -q 'twice' e5 && test $r6 -eq 2 && test $r7 -eq 0 && grep -q 'serve .--host' h.txt")
# A scene no machine could hold (the dam break at dx = 1e-6 m: 6.5e9 particles) is refused before any particle
# is made: exit 2, /resolution/dx named, no output folder (it used to set out to make them all).
add_test(NAME cli.run_refuses_a_scene_beyond_memory
         COMMAND sh -c "rm -rf tiny; sed 's/\"dx\": 0.00142875/\"dx\": 1e-6/' ${PROJECT_SOURCE_DIR}/scenes/dambreak-2d.json > tiny.json; \
           grep -q '1e-6' tiny.json && $<TARGET_FILE:snowsph> run tiny.json --out tiny 2>e; rc=$?; \
           test $rc -eq 2 && grep -q '/resolution/dx: the scene would make more than' e && test ! -e tiny")
# Ctrl-C (SIGINT) stops a run as `cancelled`, exit 1, outputs still written. (The Kato preview to 4 s: about a
# minute here, so the signal at 3 s lands mid-run on any machine; the 2-D dam break took 3.8 s, and a machine
# a quarter faster would have finished it first.)
add_test(NAME cli.interrupt_cancels_run
         COMMAND sh -c "rm -rf int; timeout --preserve-status -s INT 3 $<TARGET_FILE:snowsph> run ${PROJECT_SOURCE_DIR}/scenes/kato-a-preview.json --out int --no-frames; rc=$?; test $rc -eq 1 && grep -q '\"status\": \"cancelled\"' int/summary.json && test -s int/series.csv")

# The stability monitor's warnings are printed at the end of a run (a dam break whose front passes Mach 0.3).
add_test(NAME cli.run_prints_stability_warnings
         COMMAND sh -c "rm -rf mw; $<TARGET_FILE:snowsph> run ${PROJECT_SOURCE_DIR}/tests/data/mach-warning-2d.json --out mw --no-frames --threads 1 2>/dev/null | grep -q 'snowsph: warning: max speed .* is Mach'")

# The bench's in-process efficiency (bench --child interleave) steps a 1-thread and a 2-thread simulation of one
# scene by turns and needs them in the same state: it exits 3 when their positions part. So this is also a check
# that a water run and an implicit snow run give the same bits on 1 and 2 threads, over many steps.
add_test(NAME bench.interleave_lockstep_dambreak
         COMMAND $<TARGET_FILE:snowsph> bench --child interleave --particles 20000 --steps 10 --rounds 4 --warmup 0)
add_test(NAME bench.interleave_lockstep_kato_preview
         COMMAND $<TARGET_FILE:snowsph> bench --child interleave --scene ${PROJECT_SOURCE_DIR}/scenes/kato-a-preview.json
                 --steps 25 --rounds 4 --warmup 0)
set_tests_properties(bench.interleave_lockstep_dambreak bench.interleave_lockstep_kato_preview PROPERTIES PROCESSORS 2)

# Peak memory per particle (VmHWM less the start's VmRSS: setup, simulation and two steps) of the CaseDambreak
# tank with 3 x 10^5 fluid particles on 2 threads, so that a regression shows without the 10^6 bench (session
# 16's setup search, found only in session 19, read 387 B here against 327). At 10^6 the same reads 293 B
# (issue 8's target: 300); here the fixed part of the memory adds about 30 B. The bounds leave 7 %.
foreach(nb_bound IN ITEMS "cell_scan;350" "verlet_list;680")
  list(GET nb_bound 0 nb)
  list(GET nb_bound 1 bound)
  add_test(NAME memory.${nb}_peak_bytes_per_particle
           COMMAND sh -c "$<TARGET_FILE:snowsph> bench --child dambreak --particles 300000 --neighbors ${nb} --threads 2 --steps 2 --repeats 1 --warmup 0 | awk '/^@bytes_per_particle / { b = $2 } END { printf \"peak %.1f B per particle (bound ${bound})\\n\", b; exit !(b > 0 && b <= ${bound}) }'")
endforeach()

# The job service over real HTTP on loopback (tests/service): in-process servers on free ports, and
# `snowsph serve` as a child process for crash recovery and graceful shutdown.
add_executable(test_service
  service/http_client.cpp
  service/test_flow.cpp
  service/test_errors.cpp
  service/test_http.cpp
  service/test_jobs.cpp
  service/test_process.cpp
  service/test_study.cpp
  service/test_study_spec.cpp
)
target_link_libraries(test_service PRIVATE snowsph_service GTest::gtest_main)
# The tests set only the ServiceOptions fields they need ({.workers = 2}).
target_compile_options(test_service PRIVATE -Wno-missing-field-initializers)
target_compile_definitions(test_service PRIVATE SNOWSPH_SCENES="${PROJECT_SOURCE_DIR}/scenes"
                                                SNOWSPH_EXE="$<TARGET_FILE:snowsph>")
add_dependencies(test_service snowsph)
gtest_discover_tests(test_service DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
# `snowsph serve` with a bad option exits 2 and names the option.
add_test(NAME cli.serve_bad_option_exits_2
         COMMAND sh -c "$<TARGET_FILE:snowsph> serve --port 70000 2>err.txt; rc=$?; test $rc -eq 2 && grep -q -- '--port must be' err.txt")

# The web page in a real browser (tests/browser/browser.cmake).
include(${CMAKE_CURRENT_SOURCE_DIR}/browser/browser.cmake)
