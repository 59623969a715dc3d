# the daemon's parts: hashing, event store, job projection, job service, options
chute_add_test(server_tests
  sha256_test.cpp
  event_store_test.cpp
  job_fold_test.cpp
  job_service_test.cpp
  options_test.cpp
  http_head_test.cpp
  job_faults_test.cpp
)
target_link_libraries(server_tests PRIVATE chute_server PkgConfig::SQLITE3 httplib::httplib nlohmann_json::nlohmann_json)

# the campaign service on an in-memory store
chute_add_test(campaign_server_tests campaign_service_test.cpp)
target_link_libraries(campaign_server_tests PRIVATE chute_server nlohmann_json::nlohmann_json)
