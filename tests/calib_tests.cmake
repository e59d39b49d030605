# The brightness-modulated velocity model (core) and the calibration that trains it (calib).
reach_test(test_velocity_model
  SOURCES unit/test_velocity.cpp unit/test_gmm.cpp unit/test_brightness.cpp
  LIBS reach_core nlohmann_json::nlohmann_json
  LABELS unit)
reach_test(test_calib_model
  SOURCES unit/test_calib_model.cpp
  LIBS reach_calib
  LABELS unit)
# `reach speed`: the curve of eq. 9 at its three anchor points.
add_test(NAME cli.speed_curve COMMAND $<TARGET_FILE:reach> speed --sigma 0.2 --d=-1,0.2,1)
set_tests_properties(cli.speed_curve PROPERTIES LABELS "unit" PASS_REGULAR_EXPRESSION "^-1 18\n0.2 27\n1 36\n$")
add_test(NAME cli.speed_rejects_d_outside_range COMMAND $<TARGET_FILE:reach> speed --sigma 0 --d 1.5)
set_tests_properties(cli.speed_rejects_d_outside_range PROPERTIES LABELS "unit" WILL_FAIL TRUE)
# The calibration protocol against EEG sources (the virtual subject, broken sources).
reach_test(test_calib_protocol
  SOURCES unit/test_calib_protocol.cpp unit/test_calib_markers.cpp
  LIBS reach_calib reach_eeg
  LABELS unit)
add_test(NAME cli.calibrate_virtual_json
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_calibrate.cmake)
set_tests_properties(cli.calibrate_virtual_json PROPERTIES LABELS "integration")
