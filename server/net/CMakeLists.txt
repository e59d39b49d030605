# reach_net: the HTTP + WebSocket server (Boost.Beast, header-only, kept out of the public header).
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(Threads REQUIRED)
add_library(reach_net
  src/util.cpp      # no Beast: routing, decoding, static path resolution, error bodies
  src/server.cpp    # the only Beast translation unit of the library
)
target_include_directories(reach_net PUBLIC include PRIVATE src)
target_link_libraries(reach_net
  PUBLIC reach_core
  PRIVATE Boost::system Threads::Threads nlohmann_json::nlohmann_json)
