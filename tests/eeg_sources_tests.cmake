# EEG sources: the source interface, the virtual subject, file replay.
reach_test(test_eeg_sources
  SOURCES unit/test_eeg_sources.cpp unit/test_montage_source.cpp unit/test_raw_recording.cpp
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
# Exports (biosig_writer: GDF 2.20, EDF+, BDF+) read by readers other than libbiosig.
# EDFlib (Debian's libedf-dev, which scripts/install-deps installs), a strict EDF+/BDF+ reader.
find_library(EDFLIB_LIBRARY edf)
find_path(EDFLIB_INCLUDE_DIR edflib.h)
if(EDFLIB_LIBRARY AND EDFLIB_INCLUDE_DIR)
  reach_test(test_edflib_exports
    SOURCES integration/test_edflib_exports.cpp
    LIBS reach_eeg ${EDFLIB_LIBRARY}
    LABELS integration)
  target_include_directories(test_edflib_exports PRIVATE ${EDFLIB_INCLUDE_DIR})
else()
  # Without it the check is not done: said by a failing test, never skipped in silence.
  add_test(NAME test_edflib_exports.missing
    COMMAND sh -c "echo 'EDFlib (libedf-dev) is not installed: scripts/install-deps installs it' >&2; exit 1")
  set_tests_properties(test_edflib_exports.missing PROPERTIES LABELS integration)
endif()
# MNE 1.3 (Debian's python3-mne) reads what `reach export --recording` writes in each format.
add_test(NAME export.mne_reads_gdf_edf_bdf
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/export_mne.py $<TARGET_FILE:reach>)
set_tests_properties(export.mne_reads_gdf_edf_bdf PROPERTIES LABELS "integration" TIMEOUT 300)
# `reach export --bids` of a store a real `reach serve` made: python3-bids-validator and MNE.
add_test(NAME export.bids_from_a_served_store
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/export_bids.py $<TARGET_FILE:reach>)
set_tests_properties(export.bids_from_a_served_store PROPERTIES LABELS "integration" TIMEOUT 600)
