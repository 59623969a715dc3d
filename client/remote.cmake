# Remote commands (submit, list, status, watch, profiles, cancel, resume): a client of chuted.
list(APPEND CHUTE_CLIENT_SOURCES remote_cmds.cpp remote_client.cpp)
# The chute target is made after this file is included, so link cpp-httplib (through its
# pkg-config target: its defines change the library's ABI) once the target exists.
cmake_language(DEFER CALL target_link_libraries chute PRIVATE httplib::httplib)
