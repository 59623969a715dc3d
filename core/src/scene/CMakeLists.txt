# the paper's chute scene from a spec
target_sources(chute_core PRIVATE chute.cpp)
