# measurement: geometry, sampler, fits, result JSON, and the client's export commands
chute_add_test(measure_tests
  core/measure_geometry_test.cpp
  core/measure_profiles_test.cpp
  core/fits_test.cpp
  core/measure_results_test.cpp
  core/measure_run_test.cpp
  ${PROJECT_SOURCE_DIR}/client/results_cmds.cpp
  ${PROJECT_SOURCE_DIR}/client/run_output.cpp
)
target_include_directories(measure_tests PRIVATE ${PROJECT_SOURCE_DIR}/client)
chute_add_test(measure_no_allocation_tests core/measure_no_allocation_test.cpp)
