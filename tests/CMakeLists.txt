include(GoogleTest)

# chute_add_test(NAME SOURCES...): one gtest executable, each TEST its own ctest entry.
function(chute_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE chute::core GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # passive OpenMP waiting: ctest -j runs several multi-threaded tests on two cores
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endfunction()

chute_add_test(engine_tests
  core/contact_law_test.cpp
  core/collision_test.cpp
  core/neighbour_test.cpp
  core/conservation_test.cpp
  core/determinism_test.cpp
  core/spec_test.cpp
  core/chute_scene_test.cpp
  core/stability_test.cpp
  core/start_from_test.cpp
)
chute_add_test(no_allocation_tests core/no_allocation_test.cpp)

foreach(area measure checkpoint server python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
  endif()
endforeach()
include(${CMAKE_CURRENT_SOURCE_DIR}/dashboard/tests.cmake)
include(${CMAKE_SOURCE_DIR}/docker/tests.cmake)
