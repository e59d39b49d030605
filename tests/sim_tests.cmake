# --- sim: the UR5 model, the Bullet arm, the speedl controller, the `reach arm` command ---
reach_test(test_sim
  SOURCES unit/test_sim_kinematics.cpp unit/test_sim_board.cpp
  LIBS reach_sim
  LABELS unit)
reach_test(test_sim_arm
  SOURCES integration/test_sim_arm.cpp
  LIBS reach_sim
  LABELS integration)
add_test(NAME cli.arm_follow_json
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_arm.cmake)
set_tests_properties(cli.arm_follow_json PROPERTIES LABELS "integration")
reach_test(test_sim_ur_script
  SOURCES integration/test_sim_ur_script_arm.cpp
  LIBS reach_sim
  LABELS integration)
