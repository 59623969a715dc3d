# Python tests against the real chuted: the Python client (client/python/tests) and the
# OpenAPI document both ways (tests/openapi). Debian's python3 has the packages setup.sh installs.
find_program(CHUTE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(CHUTE_PYTHON3 NAMES python3)
find_program(CHUTE_NODE NAMES node nodejs)

# chute_add_pytest(NAME DIR): pytest on DIR, the build's chuted in $CHUTED; skipped (77)
# with the reason printed when pytest or a package it imports is missing.
function(chute_add_pytest name dir)
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -E env CHUTED=$<TARGET_FILE:chuted> OMP_WAIT_POLICY=PASSIVE
                   PYTHONDONTWRITEBYTECODE=1 HYPOTHESIS_STORAGE_DIRECTORY=${CMAKE_BINARY_DIR}/hypothesis
                   ${CHUTE_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/pytest-or-skip.py ${dir}
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endfunction()

if(CHUTE_PYTHON3 AND TARGET chuted)
  chute_add_pytest(python_client_against_daemon client/python/tests)
  chute_add_pytest(openapi_daemon_conforms_to_document tests/openapi)
endif()
if(CHUTE_NODE)
  add_test(NAME openapi_document_is_valid
           COMMAND ${CHUTE_NODE} ${CMAKE_SOURCE_DIR}/tests/openapi/validate.mjs ${CMAKE_SOURCE_DIR}/server/openapi.json)
  set_tests_properties(openapi_document_is_valid PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()

# core/'s include graph: no cycle among the files, no folder including one above it
if(CHUTE_PYTHON3)
  add_test(NAME core_includes_form_layers_without_cycles
           COMMAND ${CHUTE_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/check-includes.py ${CMAKE_SOURCE_DIR})
endif()
