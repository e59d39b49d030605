add_library(reach_eval
  src/offline_eval.cpp
)
target_include_directories(reach_eval PUBLIC include)
target_link_libraries(reach_eval PUBLIC reach_core reach_eeg PRIVATE nlohmann_json::nlohmann_json)
