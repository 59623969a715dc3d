# `chute profiles` and `chute plot`: exports of a result document
list(APPEND CHUTE_CLIENT_SOURCES results_cmds.cpp)
