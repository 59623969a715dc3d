# libFuzzer harnesses (clang only; scripts/fuzz-*.sh build and run them). The HTTP harness
# needs the daemon's library and is built here; the spec harness needs only the spec parser
# and scripts/fuzz-spec.sh compiles it directly.
include(${CMAKE_CURRENT_SOURCE_DIR}/http.cmake)
