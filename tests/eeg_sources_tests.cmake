# EEG sources (issue 4): the source interface, the virtual subject, file replay.
reach_test(test_eeg_sources
  SOURCES unit/test_eeg_sources.cpp
  LIBS reach_eeg
  LABELS unit)
reach_test(test_virtual_subject
  SOURCES unit/test_virtual_subject.cpp
  LIBS reach_eeg reach_core
  LABELS unit)
reach_test(test_file_replay
  SOURCES integration/test_file_replay.cpp
  LIBS reach_eeg
  LABELS "integration;needs_data")
# `reach cohort`: the default cohort through the project's own calibration sits in the bands of
# the paper's offline figures (CCA 90.5 % ± 3, brightness 69.1 % ± 4).
add_test(NAME cli.cohort_matches_paper_offline_figures
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_cohort.cmake)
set_tests_properties(cli.cohort_matches_paper_offline_figures PROPERTIES LABELS "integration")
# Hardware through libeegdev, tested with its datafile plugin on the shared GDF file.
if(TARGET reach_eeg AND EEGDEV_LIBRARY AND EEGDEV_INCLUDE_DIR)
  reach_test(test_eegdev_source
    SOURCES integration/test_eegdev_source.cpp
    LIBS reach_eeg
    LABELS "integration;needs_data")
endif()
reach_test(test_biosig_precheck SOURCES unit/test_biosig_precheck.cpp LIBS reach_eeg LABELS unit)
