# measurement: sphere–cell volumes, profile sampler, fits, result JSON and exports
list(APPEND CHUTE_CORE_SOURCES
  src/measure_geometry.cpp
  src/measure_profiles.cpp
  src/fits.cpp
  src/measure_results.cpp
)
