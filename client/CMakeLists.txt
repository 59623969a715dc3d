# chute: the CLI. Runs a job locally (run, resume, inspect; exports of a result document:
# profiles, plot) or talks to chuted (submit, list, status, watch, profiles, cancel, resume).
# chute_cli holds every command but main(), so that tests link the commands they check.
add_library(chute_cli STATIC
  progress_bar.cpp
  run_output.cpp
  results_cmds.cpp
  remote_cmds.cpp
  remote_client.cpp
  checkpoint_cmds.cpp
  campaign_cmds.cpp
  snapshot_cmds.cpp
)
target_include_directories(chute_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# cpp-httplib through its pkg-config target: its defines change the library's ABI
target_link_libraries(chute_cli PUBLIC chute::core PRIVATE httplib::httplib)

add_executable(chute main.cpp)
target_link_libraries(chute PRIVATE chute_cli)
