# The HTTP request path: front, library parser and /v1 routes over loopback.
add_executable(http_request_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/http_request_fuzz.cpp)
target_link_libraries(http_request_fuzz PRIVATE chute_server httplib::httplib nlohmann_json::nlohmann_json)
target_link_options(http_request_fuzz PRIVATE -fsanitize=fuzzer)
