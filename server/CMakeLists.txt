# chuted: the job daemon. chute_server holds everything but main(), so the tests link it.
add_library(chute_server STATIC
  sha256.cpp
  sqlite_store.cpp
  memory_store.cpp
  events.cpp
  jobs.cpp
  job_json.cpp
  run_source.cpp
  job_service.cpp
  http_api.cpp
  campaigns.cpp
  options.cpp
)
target_include_directories(chute_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(chute_server
  PUBLIC chute::core Threads::Threads
  PRIVATE PkgConfig::SQLITE3 httplib::httplib nlohmann_json::nlohmann_json)

add_executable(chuted main.cpp)
target_link_libraries(chuted PRIVATE chute_server httplib::httplib)
