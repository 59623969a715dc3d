# chute_core's sources, a folder per layer as in core/include/chute (contact/ is header-only),
# from the bottom up; each folder lists its own.
add_subdirectory(engine)    # grains, the box, the neighbour list, the step loop
add_subdirectory(spec)      # the job's description and its JSON
add_subdirectory(scene)     # the paper's chute from a spec
add_subdirectory(measure)   # sphere–cell volumes, the profile sampler, the result document
add_subdirectory(run)       # the protocol driver, its observers and checkpointable state, the job vocabulary
add_subdirectory(io)        # checkpoints, trajectories, atomic writes
add_subdirectory(analysis)  # fits and campaigns
