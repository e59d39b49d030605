# reach_sim_bench: the simulated UR5 stepping at 500 Hz under the speedl controller; reports the
# real-time factor (simulated seconds per wall second) as the counter `realtime_x`.
add_executable(reach_sim_bench ${CMAKE_CURRENT_LIST_DIR}/bench_sim.cpp)
target_link_libraries(reach_sim_bench PRIVATE reach_sim benchmark::benchmark)
