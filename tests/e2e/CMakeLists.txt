# end-to-end tests that start the real chuted and chute
chute_add_test(e2e_tests
  daemon.cpp
  daemon_test.cpp
  client_test.cpp
  http_limits_test.cpp
  spec_input_test.cpp
  watch_test.cpp
)
target_link_libraries(e2e_tests PRIVATE chute_server httplib::httplib nlohmann_json::nlohmann_json)
target_compile_definitions(e2e_tests PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>")
add_dependencies(e2e_tests chuted chute)

# campaigns through the real daemon and the real client
chute_add_test(campaign_e2e_tests
  daemon.cpp
  campaign_test.cpp
)
target_link_libraries(campaign_e2e_tests PRIVATE chute_server httplib::httplib nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_e2e_tests PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>")
add_dependencies(campaign_e2e_tests chuted chute)
