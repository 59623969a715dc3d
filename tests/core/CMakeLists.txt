chute_add_test(engine_tests
  contact_law_test.cpp
  collision_test.cpp
  neighbour_test.cpp
  conservation_test.cpp
  determinism_test.cpp
  spec_test.cpp
  chute_scene_test.cpp
  stability_test.cpp
  start_from_test.cpp
  steady_state_test.cpp
)
chute_add_test(no_allocation_tests no_allocation_test.cpp)
# the committed digests of a fixed run (scripts/digest-builds.sh runs it in the scalar build too)
chute_add_test(golden_digest_tests golden_digest_test.cpp)

# checkpoint / restart: bit-identical resume, file format and corruption modes, the client
chute_add_test(checkpoint_tests
  checkpoint_test.cpp
  checkpoint_format_test.cpp
  checkpoint_cli_test.cpp
  cli_input_test.cpp
)
find_program(CHUTE_H5DUMP_PROGRAM h5dump)
if(NOT CHUTE_H5DUMP_PROGRAM)
  set(CHUTE_H5DUMP_PROGRAM "")
endif()
target_link_libraries(checkpoint_tests PRIVATE chute_cli)
target_compile_definitions(checkpoint_tests PRIVATE CHUTE_CLI="$<TARGET_FILE:chute>" CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           CHUTE_H5DUMP="${CHUTE_H5DUMP_PROGRAM}")
add_dependencies(checkpoint_tests chute)

# measurement: geometry, sampler, fits, result JSON, and the client's export commands (chute_cli)
chute_add_test(measure_tests
  measure_geometry_test.cpp
  measure_profiles_test.cpp
  fits_test.cpp
  measure_results_test.cpp
  measure_run_test.cpp
)
target_link_libraries(measure_tests PRIVATE chute_cli)
chute_add_test(measure_no_allocation_tests measure_no_allocation_test.cpp)

# campaigns: member grids, the theta_1 bisection, the cross-run fits (pure, in core)
chute_add_test(campaign_tests
  campaign_spec_test.cpp
  campaign_cross_fits_test.cpp
  campaign_report_test.cpp
)
target_link_libraries(campaign_tests PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_tests PRIVATE CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# particles for ParaView: XDMF sidecars, the trajectory observer, `chute snapshot`
chute_add_test(snapshot_tests snapshot_test.cpp)
target_compile_definitions(snapshot_tests PRIVATE CHUTE_CLI="$<TARGET_FILE:chute>")
add_dependencies(snapshot_tests chute)

# the LAMMPS files of the benchmarks (built with them)
if(TARGET chute_bench_lammps)
  chute_add_test(lammps_io_tests lammps_io_test.cpp)
  target_link_libraries(lammps_io_tests PRIVATE chute_bench_lammps)
endif()
