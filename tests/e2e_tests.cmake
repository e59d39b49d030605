# Browser tests of the web client: Node's test runner drives Debian's Chromium through
# playwright-core (from web/node_modules) against a real `reach serve` on a free loopback port
# with a temporary database, serving the client built into ${CMAKE_BINARY_DIR}/web. Screenshots
# of every page go to ${CMAKE_BINARY_DIR}/e2e-screenshots. They need node and /usr/bin/chromium
# (scripts/install-deps); without them they fail, never skip. One at a time (PROCESSORS 2,
# RESOURCE_LOCK): the flicker test needs a steady frame rate.
if(DEFINED REACH_BUILD_WEB AND NOT REACH_BUILD_WEB)
  return()  # the client is switched off (-DREACH_BUILD_WEB=OFF): nothing to test in a browser
endif()
find_program(REACH_E2E_NODE node)
if(NOT REACH_E2E_NODE)
  set(REACH_E2E_NODE node)
endif()
foreach(t stimulus_frames stimulus_modes console_flow)
  add_test(NAME e2e.${t}
    COMMAND ${REACH_E2E_NODE} --test ${CMAKE_CURRENT_LIST_DIR}/e2e/${t}.test.mjs
    WORKING_DIRECTORY ${CMAKE_CURRENT_LIST_DIR}/..)
  set_tests_properties(e2e.${t} PROPERTIES
    LABELS "e2e"
    TIMEOUT 300
    PROCESSORS 2
    RESOURCE_LOCK reach_browser
    ENVIRONMENT "REACH_BIN=$<TARGET_FILE:reach>;REACH_WEB_ROOT=${CMAKE_BINARY_DIR}/web;REACH_E2E_OUT=${CMAKE_BINARY_DIR}/e2e-screenshots")
endforeach()
