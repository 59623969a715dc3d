# chute resume, chute inspect, and the checkpointing of chute run --checkpoint-dir
list(APPEND CHUTE_CLIENT_SOURCES checkpoint_cmds.cpp)
