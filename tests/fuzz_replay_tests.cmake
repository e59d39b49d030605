# The libFuzzer targets replayed in every build: each target's corpus and a fixed
# set of its mutations (tests/fuzz/replay_main.cpp), so CI runs every target for a bounded time;
# `make fuzz` explores with coverage in a clang build.
function(reach_fuzz_replay NAME MUTATIONS)
  add_executable(${NAME}_replay fuzz/${NAME}.cpp fuzz/replay_main.cpp)
  target_link_libraries(${NAME}_replay PRIVATE ${ARGN})
  add_test(NAME fuzz_replay.${NAME}
    COMMAND ${NAME}_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${NAME} ${MUTATIONS})
  set_tests_properties(fuzz_replay.${NAME} PROPERTIES LABELS "unit;fuzz" TIMEOUT 300)
endfunction()

reach_fuzz_replay(fuzz_rest_body 200000 reach_service)
reach_fuzz_replay(fuzz_ws_message 200000 reach_service)
reach_fuzz_replay(fuzz_eeg_stream 200000 reach_eeg)
reach_fuzz_replay(fuzz_model_json 50000 reach_calib nlohmann_json::nlohmann_json)
reach_fuzz_replay(fuzz_recording 20000 reach_calib)
reach_fuzz_replay(fuzz_biosig 20000 reach_eeg)
