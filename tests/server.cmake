# The daemon: unit tests of its parts, and end-to-end tests that start the real chuted.
chute_add_test(server_tests
  server/sha256_test.cpp
  server/event_store_test.cpp
  server/job_fold_test.cpp
  server/job_service_test.cpp
  server/options_test.cpp
)
target_link_libraries(server_tests PRIVATE chute_server PkgConfig::SQLITE3 nlohmann_json::nlohmann_json)

chute_add_test(e2e_tests
  e2e/daemon.cpp
  e2e/daemon_test.cpp
  e2e/client_test.cpp
  e2e/watch_test.cpp
)
target_link_libraries(e2e_tests PRIVATE chute_server httplib::httplib nlohmann_json::nlohmann_json)
target_compile_definitions(e2e_tests PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>")
add_dependencies(e2e_tests chuted chute)
