# reach_calib_bench: training a calibration model on the standard protocol (32 trials × 7 s,
# 9 channels, 512 Hz) and its stages. Run: build/bin/reach_calib_bench (pin with taskset -c 0).
add_executable(reach_calib_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench_calib.cpp)
target_link_libraries(reach_calib_bench PRIVATE reach_calib reach_core benchmark::benchmark)
