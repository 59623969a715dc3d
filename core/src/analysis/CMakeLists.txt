# fits of the profiles
target_sources(chute_core PRIVATE fits.cpp)
