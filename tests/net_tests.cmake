# reach_net: the HTTP + WebSocket server, exercised over real sockets on 127.0.0.1.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(Threads REQUIRED)
# The blocking test client (Beast); the app's tests link it too.
add_library(reach_net_test_client STATIC support/net_test_client.cpp)
target_include_directories(reach_net_test_client PUBLIC support)
reach_sanitized_test_code(reach_net_test_client)
target_link_libraries(reach_net_test_client PUBLIC reach_net Boost::system Threads::Threads)

reach_test(test_net_util
  SOURCES unit/test_net_util.cpp
  LIBS reach_net nlohmann_json::nlohmann_json
  LABELS unit)
target_include_directories(test_net_util PRIVATE ${PROJECT_SOURCE_DIR}/server/net/src)
reach_test(test_net_http
  SOURCES unit/test_net_http.cpp
  LIBS reach_net reach_net_test_client nlohmann_json::nlohmann_json
  LABELS integration)
reach_test(test_net_ws
  SOURCES unit/test_net_ws.cpp
  LIBS reach_net reach_net_test_client nlohmann_json::nlohmann_json
  LABELS integration)
