# reach_study: the paper's experiment on a cohort (protocol runner), its tables, statistics
# (RM-ANOVA, paired t-tests), SVG figures and report.md. The analysis half needs only tables of
# trials, so it runs on recorded sessions of real people as well.
add_library(reach_study
  src/stats.cpp
  src/tables.cpp
  src/analysis.cpp
  src/protocol.cpp
  src/svg.cpp
  src/report.cpp)
target_include_directories(reach_study PUBLIC include)
target_link_libraries(reach_study PUBLIC reach_task reach_calib reach_eeg reach_sim reach_core
  PRIVATE nlohmann_json::nlohmann_json)
