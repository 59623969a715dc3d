# chute_core: the engine, the chute scene and protocol, measurement, fits, checkpoints.
# core/src mirrors core/include/chute; each folder lists its own sources.
add_library(chute_core STATIC)
add_library(chute::core ALIAS chute_core)
target_include_directories(chute_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(chute_core PUBLIC Eigen3::Eigen hdf5::hdf5 hdf5::hdf5_cpp
                      nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
add_subdirectory(src)
add_subdirectory(tools)
