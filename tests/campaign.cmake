# campaigns: member grids, the theta_1 bisection, the cross-run fits (pure, in core)
chute_add_test(campaign_tests
  core/campaign_spec_test.cpp
  core/campaign_cross_fits_test.cpp
)
target_link_libraries(campaign_tests PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_tests PRIVATE CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# campaigns through the real daemon and the real client
chute_add_test(campaign_e2e_tests
  e2e/daemon.cpp
  e2e/campaign_test.cpp
)
target_link_libraries(campaign_e2e_tests PRIVATE chute_server httplib::httplib nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_e2e_tests PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>")
add_dependencies(campaign_e2e_tests chuted chute)

# the campaign service on an in-memory store
chute_add_test(campaign_server_tests server/campaign_service_test.cpp)
target_link_libraries(campaign_server_tests PRIVATE chute_server nlohmann_json::nlohmann_json)
