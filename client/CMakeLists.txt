# chute: the CLI. Runs a job locally (run, resume, inspect; exports of a result document:
# profiles, plot) or talks to chuted (submit, list, status, watch, profiles, cancel, resume).
add_executable(chute
  main.cpp
  progress_bar.cpp
  run_output.cpp
  results_cmds.cpp
  remote_cmds.cpp
  remote_client.cpp
  checkpoint_cmds.cpp
  campaign_cmds.cpp
  snapshot_cmds.cpp
)
# cpp-httplib through its pkg-config target: its defines change the library's ABI
target_link_libraries(chute PRIVATE chute::core httplib::httplib)
