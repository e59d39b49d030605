# The online session loop (server/task): metrics, targets and validation (pure), then whole
# sessions against the virtual subject and the simulated arm (fast and one in real time).
reach_test(test_task
  SOURCES unit/test_task_metrics.cpp unit/test_gaze_trace.cpp
  LIBS reach_task
  LABELS unit)
reach_test(test_task_session
  SOURCES integration/test_task_session.cpp
  LIBS reach_task
  LABELS integration)
# The three methods over several virtual subjects (the paper's comparison, measured).
reach_test(test_task_cohort
  SOURCES integration/test_task_cohort.cpp
  LIBS reach_task
  LABELS "integration;slow"
  COST 12)
