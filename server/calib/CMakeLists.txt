# reach_calib: the trained calibration model as a value (JSON with format_version) and the
# training that produces it from calibration trials.
add_library(reach_calib
  src/model.cpp
  src/train.cpp
  src/protocol.cpp
  src/markers.cpp
)
target_include_directories(reach_calib PUBLIC include)
target_compile_definitions(reach_calib PRIVATE REACH_VERSION="${PROJECT_VERSION}")
target_link_libraries(reach_calib PUBLIC reach_core reach_eeg nlohmann_json::nlohmann_json)
