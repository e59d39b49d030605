add_library(reach_eeg
  src/recording.cpp
  src/exo_dataset.cpp
  src/biosig_reader.cpp
  src/mat_reader.cpp
  src/source.cpp
  src/virtual_subject.cpp
  src/file_replay.cpp
  src/eeg_stream.cpp
  src/network_input.cpp
)
target_include_directories(reach_eeg PUBLIC include)
target_link_libraries(reach_eeg PUBLIC reach_core PRIVATE PkgConfig::MATIO PkgConfig::BIOSIG nlohmann_json::nlohmann_json)
