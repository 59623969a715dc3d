# checkpoint / restart: bit-identical resume, file format and corruption modes, the client
chute_add_test(checkpoint_tests
  core/checkpoint_test.cpp
  core/checkpoint_format_test.cpp
  core/checkpoint_cli_test.cpp
  core/cli_input_test.cpp
)
find_program(CHUTE_H5DUMP_PROGRAM h5dump)
if(NOT CHUTE_H5DUMP_PROGRAM)
  set(CHUTE_H5DUMP_PROGRAM "")
endif()
target_include_directories(checkpoint_tests PRIVATE ${PROJECT_SOURCE_DIR}/client)
target_compile_definitions(checkpoint_tests PRIVATE CHUTE_CLI="$<TARGET_FILE:chute>" CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           CHUTE_H5DUMP="${CHUTE_H5DUMP_PROGRAM}")
add_dependencies(checkpoint_tests chute)
