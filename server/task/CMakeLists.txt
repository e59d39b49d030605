# reach_task: the online session loop (decode, velocity law, cursor, arm, task, metrics).
add_library(reach_task
  src/task.cpp
  src/session.cpp
  src/session_loop.cpp
  src/session_trial.cpp
  src/session_step.cpp
  src/gaze_trace.cpp)
target_include_directories(reach_task PUBLIC include)
target_link_libraries(reach_task PUBLIC reach_core reach_eeg reach_calib reach_sim)
find_package(Threads REQUIRED)
target_link_libraries(reach_task PUBLIC Threads::Threads)
