# The dashboard in a real browser (tests/dashboard/dashboard_test.mjs): Debian's chromium
# driven by playwright-core (npm ci --prefix tests/dashboard); skipped (77) with the reason
# printed when either is missing, or when chuted was built without its dashboard.
find_program(CHUTE_NODE NAMES node nodejs)
if(CHUTE_NODE AND TARGET chuted)
  set(_artefacts ${CMAKE_BINARY_DIR}/artefacts/dashboard)
  file(MAKE_DIRECTORY ${_artefacts})
  add_test(NAME dashboard_follows_a_running_job_in_a_real_browser
           COMMAND ${CHUTE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_test.mjs
                   $<TARGET_FILE:chuted> ${_artefacts})
  set_tests_properties(dashboard_follows_a_running_job_in_a_real_browser
                       PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
