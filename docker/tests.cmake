# docker/test.sh: builds docker/Dockerfile and runs the image where a Docker engine is
# reachable; skipped (77) with the reason printed elsewhere.
add_test(NAME docker_image_builds_and_answers_health COMMAND ${CMAKE_SOURCE_DIR}/docker/test.sh)
set_tests_properties(docker_image_builds_and_answers_health PROPERTIES TIMEOUT 1800 SKIP_RETURN_CODE 77)
