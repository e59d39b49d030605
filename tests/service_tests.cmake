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
  set_tests_properties(service.${t} PROPERTIES LABELS "integration" TIMEOUT 600)
endforeach()
# Uploads a real GDF of the shared data set (fails with instructions when it is missing).
add_test(NAME service.recordings_models
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/service/test_recordings_models.py $<TARGET_FILE:reach>)
set_tests_properties(service.recordings_models PROPERTIES LABELS "integration;needs_data" TIMEOUT 600)
