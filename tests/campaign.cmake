# campaigns: member grids, the theta_1 bisection, the cross-run fits (pure, in core)
chute_add_test(campaign_tests
  core/campaign_spec_test.cpp
  core/campaign_cross_fits_test.cpp
)
target_link_libraries(campaign_tests PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_tests PRIVATE CHUTE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

