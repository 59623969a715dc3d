# chuted: the job daemon. chute_server holds everything but main(), so the tests link it.

# The OpenAPI document is written once (openapi.json) and compiled into the daemon.
set(CHUTE_OPENAPI_JSON ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CHUTE_OPENAPI_JSON})
file(READ ${CHUTE_OPENAPI_JSON} CHUTE_OPENAPI_TEXT)
configure_file(openapi_document.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp @ONLY)

# The dashboard (GET /): its static files and uPlot, compiled in.
include(dashboard/embed.cmake)

add_library(chute_server STATIC
  sha256.cpp
  sqlite_store.cpp
  memory_store.cpp
  events.cpp
  jobs.cpp
  job_json.cpp
  run_source.cpp
  job_service.cpp
  slurm_executor.cpp
  http_api.cpp
  http_front.cpp
  http_head.cpp
  http_stream.cpp
  openapi_route.cpp
  dashboard_route.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/dashboard_files.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp
  campaigns.cpp
  options.cpp
)
# Its headers are in include/server/, included as "server/....hpp"; nothing else of the
# repository is on the include path.
target_include_directories(chute_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(chute_server
  PUBLIC chute::core Threads::Threads
  PRIVATE PkgConfig::SQLITE3 httplib::httplib nlohmann_json::nlohmann_json)

add_executable(chuted main.cpp)
target_link_libraries(chuted PRIVATE chute_server httplib::httplib)
