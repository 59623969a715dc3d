# Benchmarks. chute_throughput: particle-steps per second on two fixed chute
# states, for comparison with LAMMPS (bench/run_throughput.sh runs both).
add_executable(chute_throughput throughput.cpp)
target_link_libraries(chute_throughput PRIVATE chute_bench_lammps)
target_compile_definitions(chute_throughput PRIVATE
  CHUTE_BENCH_CACHE="${CMAKE_CURRENT_BINARY_DIR}/throughput-cache")

add_executable(chute_speed_accuracy speed_accuracy.cpp)
target_link_libraries(chute_speed_accuracy PRIVATE chute::core)

# The macroscopic speed–accuracy sweep (issue 6): bench/macro_sweep.sh runs it.
add_executable(chute_macro_sweep macro_sweep.cpp)
target_link_libraries(chute_macro_sweep PRIVATE chute::core)

# The cost of the threads of a step meeting (OpenMP region and barrier, the engine's barrier).
add_executable(chute_sync_cost sync_cost.cpp)
target_link_libraries(chute_sync_cost PRIVATE chute::core)
target_include_directories(chute_sync_cost PRIVATE ${PROJECT_SOURCE_DIR}/core/src/engine)

# The soak test of the daemon under random kill -9 (bench/soak.sh runs it; not in CI).
add_executable(chute_soak soak.cpp ${PROJECT_SOURCE_DIR}/tests/e2e/daemon.cpp)
target_include_directories(chute_soak PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(chute_soak PRIVATE httplib::httplib nlohmann_json::nlohmann_json Threads::Threads)
# the e2e harness prints a child's sanitizer report where it has no test to fail
target_compile_definitions(chute_soak PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>"
                           CHUTE_E2E_WITHOUT_GTEST)
add_dependencies(chute_soak chuted chute)

# chute_rebuild: the cost of one neighbour-list build on a checkpoint's grains.
add_executable(chute_rebuild rebuild.cpp)
target_link_libraries(chute_rebuild PRIVATE chute::core)

# LAMMPS data, parameter and dump files, shared by the tools that run LAMMPS on our grains.
add_library(chute_bench_lammps STATIC lammps_io.cpp)
target_link_libraries(chute_bench_lammps PUBLIC chute::core)

# chute_crosscheck: a chute run repeated in LAMMPS and measured by our sampler
# (bench/crosscheck.sh drives it).
add_executable(chute_crosscheck crosscheck.cpp)
target_link_libraries(chute_crosscheck PRIVATE chute_bench_lammps nlohmann_json::nlohmann_json)
