# the engine: the grain store, the neighbour list with its contact history, the step loop
target_sources(chute_core PRIVATE particles.cpp neighbours.cpp simulation.cpp)
# the four-lane contact law and neighbour search: files compiled for AVX2 (without FMA, so that it gives the
# bits of the two-lane law), chosen at run time on CPUs that have it
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(chute_core PRIVATE pair_lanes_avx2.cpp neighbour_scan_avx2.cpp)
  set_source_files_properties(pair_lanes_avx2.cpp neighbour_scan_avx2.cpp TARGET_DIRECTORY chute_core
                              PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma;-ffp-contract=off")
endif()
