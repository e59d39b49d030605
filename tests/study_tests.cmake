# The study (server/study): statistics against scipy/statsmodels golden values, the analysis of
# a hand-made trial table, reproducibility of the simulated study, and the paper's orderings on
# a small virtual cohort (slow).
reach_test(test_study
  SOURCES unit/test_study_stats.cpp unit/test_study_analysis.cpp unit/test_study_png.cpp unit/test_study_sweep.cpp
  LIBS reach_study nlohmann_json::nlohmann_json reach_opencv_decoding
  LABELS unit)
reach_test(test_study_determinism
  SOURCES integration/test_study_determinism.cpp
  LIBS reach_study
  LABELS integration
  COST 25)
# The paper's orderings on a 4-subject virtual cohort: each agrees, or the report gives a
# measured reason (slow: the whole protocol for 4 subjects, one test so it runs once, ~15 s).
reach_test(test_study_cohort
  SOURCES integration/test_study_cohort.cpp
  LIBS reach_study
  LABELS integration slow
  COST 25)
# The protocol as the paper ran it: DV/DAV on the bright stimuli, the paper-like gaze, the
# steps' gaze (slow: the whole protocol for 4 subjects).
# One CTest for the three cases, so the 4-subject study runs once (~15 s), not once per case.
add_executable(test_study_fidelity integration/test_study_protocol_fidelity.cpp)
target_link_libraries(test_study_fidelity PRIVATE reach_study GTest::gtest GTest::gtest_main)
add_test(NAME StudyFidelity.all COMMAND test_study_fidelity)
set_tests_properties(StudyFidelity.all PROPERTIES LABELS "integration;slow" TIMEOUT 600 COST 20)
# `reach experiment` (needs add_experiment_command registered in server/app).
add_test(NAME cli.experiment_json_and_report
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -DWORK=${CMAKE_CURRENT_BINARY_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_experiment.cmake)
set_tests_properties(cli.experiment_json_and_report PROPERTIES LABELS "integration" TIMEOUT 600)
# `reach experiment --sweep` on 4 subjects at two brightness ratios (slow: two whole studies).
add_test(NAME cli.experiment_sweep
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_sweep.py $<TARGET_FILE:reach>)
set_tests_properties(cli.experiment_sweep PROPERTIES LABELS "integration;slow" TIMEOUT 600 COST 45)
