add_library(reach_eeg
  src/recording.cpp
  src/exo_dataset.cpp
  src/biosig_reader.cpp
  src/biosig_fixed_header.cpp
  src/biosig_precheck.cpp
  src/biosig_events.cpp
  src/biosig_writer.cpp
  src/biosig_layout.cpp
  src/biosig_output.cpp
  src/biosig_write_gdf.cpp
  src/biosig_write_edf.cpp
  src/mat_reader.cpp
  src/source.cpp
  src/virtual_subject.cpp
  src/subject_rng.cpp
  src/subject_display.cpp
  src/subject_params.cpp
  src/subject_ssvep.cpp
  src/subject_background.cpp
  src/gaze_policy.cpp
  src/file_replay.cpp
  src/eeg_stream.cpp
  src/network_input.cpp
  src/montage_source.cpp
  src/raw_recording.cpp
)
target_include_directories(reach_eeg PUBLIC include)
target_link_libraries(reach_eeg PUBLIC reach_core PRIVATE PkgConfig::MATIO PkgConfig::BIOSIG nlohmann_json::nlohmann_json)

# Optional: acquisition hardware through libeegdev (scripts/install-deps installs it). Its
# pkg-config file names dependencies Debian ships without .pc files, so look it up directly.
find_library(EEGDEV_LIBRARY eegdev)
find_path(EEGDEV_INCLUDE_DIR eegdev.h)
if(EEGDEV_LIBRARY AND EEGDEV_INCLUDE_DIR)
  target_sources(reach_eeg PRIVATE src/eegdev_source.cpp)
  target_include_directories(reach_eeg PRIVATE ${EEGDEV_INCLUDE_DIR})
  target_link_libraries(reach_eeg PRIVATE ${EEGDEV_LIBRARY})
  target_compile_definitions(reach_eeg PUBLIC REACH_HAVE_EEGDEV=1)
  # Where its plugins are (one .so per device family): GET /devices lists them.
  get_filename_component(EEGDEV_LIBRARY_DIR ${EEGDEV_LIBRARY} DIRECTORY)
  target_compile_definitions(reach_eeg PUBLIC REACH_EEGDEV_PLUGIN_DIR="${EEGDEV_LIBRARY_DIR}/eegdev")
  message(STATUS "libeegdev: ${EEGDEV_LIBRARY} (EegdevSource built)")
else()
  message(STATUS "libeegdev not found: EegdevSource not built")
endif()
