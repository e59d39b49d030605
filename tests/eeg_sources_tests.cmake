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
