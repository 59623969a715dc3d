# the spec: validation with named errors, derived numerics, JSON in and out
target_sources(chute_core PRIVATE spec.cpp)
