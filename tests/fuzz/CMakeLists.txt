# libFuzzer targets, built with -DREACH_FUZZ=ON by clang; scripts/run-fuzz runs them
# against tests/fuzz/corpus/<target>/. Every library they link is built with
# -fsanitize=fuzzer-no-link,address,undefined (root CMakeLists.txt), so coverage reaches into it.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)

# The REST edge without the rest of the service: api_util.cpp compiled on its own with the db
# and net headers and net's Beast-free util.cpp (net::Request::header), so the REST/WS targets
# pull in neither the store, the task loop, Bullet nor the Beast translation unit.
add_library(reach_fuzz_api STATIC
  ${PROJECT_SOURCE_DIR}/server/service/src/api_util.cpp
  ${PROJECT_SOURCE_DIR}/server/net/src/util.cpp)
target_include_directories(reach_fuzz_api
  PUBLIC ${PROJECT_SOURCE_DIR}/server/service/include ${PROJECT_SOURCE_DIR}/server/net/include
         ${PROJECT_SOURCE_DIR}/db/include
  PRIVATE ${PROJECT_SOURCE_DIR}/server/net/src)
target_link_libraries(reach_fuzz_api PUBLIC reach_core nlohmann_json::nlohmann_json)

function(reach_fuzz_target NAME)
  add_executable(${NAME} ${NAME}.cpp)
  target_compile_options(${NAME} PRIVATE -fsanitize=fuzzer)
  target_link_options(${NAME} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${NAME} PRIVATE ${ARGN})
  list(APPEND REACH_FUZZ_TARGETS ${NAME})
  set(REACH_FUZZ_TARGETS ${REACH_FUZZ_TARGETS} PARENT_SCOPE)
endfunction()

reach_fuzz_target(fuzz_rest_body reach_fuzz_api)
reach_fuzz_target(fuzz_ws_message reach_fuzz_api)
reach_fuzz_target(fuzz_eeg_stream reach_eeg)
reach_fuzz_target(fuzz_model_json reach_calib nlohmann_json::nlohmann_json)
reach_fuzz_target(fuzz_recording reach_calib)
reach_fuzz_target(fuzz_biosig reach_eeg)

# `cmake --build <dir> --target fuzz` builds the targets and only the libraries they need.
add_custom_target(fuzz DEPENDS ${REACH_FUZZ_TARGETS})
