# reach_service: what `reach serve` runs — configuration, tokens, the REST routes and
# WebSockets, live sessions and calibration jobs, /metrics. Wires db, net, task, calib, eeg, sim.
find_package(OpenSSL REQUIRED)
add_library(reach_service
  src/config.cpp
  src/log.cpp
  src/metrics.cpp
  src/auth.cpp
  src/api_util.cpp
  src/views.cpp
  src/sessions.cpp
  src/session_request.cpp
  src/live_session.cpp
  src/calibrations.cpp
  src/service.cpp
  src/cluster.cpp
  src/routes_accounts.cpp
  src/routes_subjects.cpp
  src/routes_recordings.cpp
  src/routes_models.cpp
  src/routes_sessions.cpp
  src/routes_results.cpp
  src/websockets.cpp
  src/scheduling.cpp
  src/stream_input.cpp
  src/experiments.cpp
  src/devices.cpp
  src/recordings.cpp
)
target_include_directories(reach_service PUBLIC include)
target_compile_definitions(reach_service PRIVATE
  REACH_VERSION="${PROJECT_VERSION}"
  REACH_WEB_DIST="${CMAKE_BINARY_DIR}/web")
target_link_libraries(reach_service
  PUBLIC reach_db reach_net reach_task reach_study reach_calib reach_eeg reach_sim reach_core nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto)
