# libFuzzer harnesses (clang only; scripts/fuzz-*.sh build and run them). Each harness file
# fuzz/NAME.cmake adds its own targets.
file(GLOB chute_fuzz_harnesses CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(harness ${chute_fuzz_harnesses})
  include(${harness})
endforeach()
