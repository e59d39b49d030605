# reach_net: the HTTP + WebSocket server (Boost.Beast, header-only, kept out of the public header:
# only the private headers in src/ include it).
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(Threads REQUIRED)
add_library(reach_net
  src/util.cpp          # no Beast: target decoding, patterns, static path resolution, error bodies
  src/router.cpp        # no Beast: the route table and what a request is
  src/registry.cpp      # the sessions by id and the channels publish() fans out to
  src/core.cpp          # the state the sessions share: counters, the log, handler guarding
  src/listener.cpp      # accepts connections
  src/http_session.cpp  # one HTTP connection: requests, bodies and uploads, static files, responses
  src/ws_session.cpp    # one WebSocket: handshake, reads, the send queue, pings, close
  src/server.cpp        # the Server facade: start, stop, publish, stats
)
target_include_directories(reach_net PUBLIC include PRIVATE src)
target_link_libraries(reach_net
  PUBLIC reach_core
  PRIVATE Boost::system Threads::Threads nlohmann_json::nlohmann_json)
