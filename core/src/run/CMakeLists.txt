# the protocol driver (phases with step-boundary observers), the observers, their state, the job vocabulary
target_sources(chute_core PRIVATE run.cpp run_observers.cpp run_state.cpp job_vocabulary.cpp)
