# checkpoint / restart (HDF5): the file format, the directory and the checkpointer
target_sources(chute_core PRIVATE atomic_file.cpp checkpoint.cpp checkpoint_dir.cpp xdmf.cpp trajectory.cpp)
set_source_files_properties(checkpoint.cpp TARGET_DIRECTORY chute_core
                            PROPERTIES COMPILE_DEFINITIONS CHUTE_VERSION="${PROJECT_VERSION}")
