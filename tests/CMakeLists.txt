include(GoogleTest)
# per-test limit; the sanitizer builds (scripts/sanitize.sh) run several times slower
set(CHUTE_TEST_TIMEOUT 300 CACHE STRING "ctest timeout of each test [s]")

# chute_add_test(NAME SOURCES...): one gtest executable, each TEST its own ctest entry.
# Tests include their support headers from tests/ ("core/scenes.hpp", "server/test_util.hpp").
function(chute_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE chute::core GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${CMAKE_CURRENT_SOURCE_DIR})
  # passive OpenMP waiting: ctest -j runs several multi-threaded tests on two cores
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${CHUTE_TEST_TIMEOUT} ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endfunction()

add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(e2e)
add_subdirectory(slurm)
add_subdirectory(python)
include(${CMAKE_CURRENT_SOURCE_DIR}/dashboard/tests.cmake)
include(${CMAKE_SOURCE_DIR}/docker/tests.cmake)

# ParaView opens chute's XDMF sidecars with both its XDMF readers (skipped, exit 77, where
# Debian's paraview / python3-paraview are not installed)
add_test(NAME paraview_opens_snapshots
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/paraview/paraview_test.sh $<TARGET_FILE:chute>)
# RUN_SERIAL: its X render aborted once beside the other tests under ctest -j2 (it passes alone)
set_tests_properties(paraview_opens_snapshots PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
