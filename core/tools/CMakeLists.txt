# size and cost of one checkpoint of the 12,000-grain scene
add_executable(chute_checkpoint_cost checkpoint_cost.cpp)
target_link_libraries(chute_checkpoint_cost PRIVATE chute_core)
