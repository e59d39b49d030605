add_library(reach_eeg
  src/recording.cpp
  src/exo_dataset.cpp
  src/biosig_reader.cpp
  src/mat_reader.cpp
)
target_include_directories(reach_eeg PUBLIC include)
target_link_libraries(reach_eeg PUBLIC reach_core PRIVATE PkgConfig::MATIO PkgConfig::BIOSIG)
