# chute_core: engine, scene, protocol, measurement, checkpoint.
set(CHUTE_CORE_SOURCES
  src/particles.cpp
  src/neighbours.cpp
  src/simulation.cpp
  src/spec.cpp
  src/scene_chute.cpp
  src/run.cpp
)
# each area lists its own sources explicitly
foreach(area measure checkpoint campaign)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)  # appends to CHUTE_CORE_SOURCES
  endif()
endforeach()
# the four-lane contact law: one file compiled for AVX2 (without FMA, so that it gives the
# bits of the two-lane law), chosen at run time on CPUs that have it
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND CHUTE_CORE_SOURCES src/pair_lanes_avx2.cpp)
  set_source_files_properties(src/pair_lanes_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma;-ffp-contract=off")
endif()
add_library(chute_core STATIC ${CHUTE_CORE_SOURCES})
add_library(chute::core ALIAS chute_core)
target_include_directories(chute_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(chute_core PUBLIC Eigen3::Eigen hdf5::hdf5 hdf5::hdf5_cpp
                      nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
