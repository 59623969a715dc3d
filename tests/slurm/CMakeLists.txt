# The slurm executor against a real one-machine Slurm: start-cluster.sh starts it (once, shared
# by the tests) in the build tree; the tests take one lock so that they run one at a time.
add_executable(slurm_executor_e2e slurm_executor_test.cpp ${PROJECT_SOURCE_DIR}/tests/e2e/daemon.cpp)
target_link_libraries(slurm_executor_e2e PRIVATE chute::core chute_server GTest::gtest_main httplib::httplib
                      nlohmann_json::nlohmann_json)
target_include_directories(slurm_executor_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(slurm_executor_e2e PRIVATE CHUTED_BIN="$<TARGET_FILE:chuted>" CHUTE_BIN="$<TARGET_FILE:chute>"
                           START_CLUSTER="${CMAKE_CURRENT_SOURCE_DIR}/start-cluster.sh"
                           SLURM_CLUSTER_DIR="${CMAKE_CURRENT_BINARY_DIR}/cluster")
add_dependencies(slurm_executor_e2e chuted chute)
gtest_discover_tests(slurm_executor_e2e DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT ${CHUTE_TEST_TIMEOUT} RESOURCE_LOCK slurm_cluster LABELS slurm
                                ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
