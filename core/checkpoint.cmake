# Checkpoint / restart (HDF5): the file format, the directory and the schedule.
list(APPEND CHUTE_CORE_SOURCES src/checkpoint.cpp src/checkpoint_dir.cpp src/run_state.cpp)
set_source_files_properties(src/checkpoint.cpp PROPERTIES COMPILE_DEFINITIONS CHUTE_VERSION="${PROJECT_VERSION}")

# size and cost of one checkpoint of the 12,000-grain scene
add_executable(chute_checkpoint_cost tools/checkpoint_cost.cpp)
target_link_libraries(chute_checkpoint_cost PRIVATE chute_core)
