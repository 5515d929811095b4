# The application: the `snowsph` command line (later also the HTTP API and worker pool), joining solver and store.
add_executable(snowsph
  main.cpp
  cli_run.cpp
  bench.cpp
)
target_link_libraries(snowsph PRIVATE snowsph_io)
