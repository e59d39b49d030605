# reach_eeg_bench: generation speed of the virtual subject (the target is >= 1000x real time).
add_executable(reach_eeg_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench_eeg.cpp)
target_link_libraries(reach_eeg_bench PRIVATE reach_eeg benchmark::benchmark)
