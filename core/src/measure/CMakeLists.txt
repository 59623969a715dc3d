# measurement: sphere–cell volumes, the profile sampler, the bed probe, the result JSON and its exports
target_sources(chute_core PRIVATE geometry.cpp profiles.cpp results.cpp bed.cpp)
