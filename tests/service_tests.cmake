# The service (`reach serve`): configuration, tokens, metrics and request checks; then the
# whole product driven headless through REST + WebSocket on loopback.
reach_test(test_service_units
  SOURCES unit/test_service_config.cpp unit/test_service_views.cpp
  LIBS reach_service
  LABELS unit)

# Headless: a real `reach serve` on loopback, driven by Python (requests, websocket-client),
# every response checked against proto/ (scripts/proto_check.py).
foreach(t e2e_study auth_and_bad_input crash_safety websocket eeg_stream experiment kill_loop abuse store_failure fail_safe
          offline_to_service recordings_kept devices upload_memory)
  add_test(NAME service.${t}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/service/test_${t}.py $<TARGET_FILE:reach>)
  set_tests_properties(service.${t} PROPERTIES LABELS "integration" TIMEOUT 600 COST 10)
endforeach()
# The slowest of them (seconds on this 2-core machine), started first by `ctest -j`.
set_tests_properties(service.recordings_kept PROPERTIES COST 45)
set_tests_properties(service.devices PROPERTIES COST 30)
set_tests_properties(service.offline_to_service PROPERTIES COST 25)
# Uploads a real GDF of the shared data set (fails with instructions when it is missing).
add_test(NAME service.recordings_models
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/service/test_recordings_models.py $<TARGET_FILE:reach>)
set_tests_properties(service.recordings_models PROPERTIES LABELS "integration;needs_data" TIMEOUT 600)
# Two servers, two stations, on one database of the PostgreSQL fixture (tests/db_tests.cmake).
add_test(NAME service.two_servers
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/service/test_two_servers.py $<TARGET_FILE:reach>)
set_tests_properties(service.two_servers PROPERTIES LABELS "integration" TIMEOUT 600 COST 30
                     FIXTURES_REQUIRED db_postgresql ENVIRONMENT REACH_TEST_PG_STATE=${REACH_PG_TEST_STATE})
# The PostgreSQL server stopped and started again under a realtime session (a server of the
# test's own: the fixture's is shared).
add_test(NAME service.postgresql_outage
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/service/test_postgresql_outage.py $<TARGET_FILE:reach>)
set_tests_properties(service.postgresql_outage PROPERTIES LABELS "integration" TIMEOUT 600 COST 20)
