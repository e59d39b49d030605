# reach_db_bench: step-batch write latency (p50/p99 of Store::insert_steps, batches of 1, 32 and
# 256 steps) on SQLite and on PostgreSQL over a Unix socket, side by side. It starts its own
# PostgreSQL server (tests/support/pg_test_server.{sh,hpp}). Run: build/bin/reach_db_bench.
add_executable(reach_db_bench ${CMAKE_CURRENT_LIST_DIR}/bench_db.cpp)
target_link_libraries(reach_db_bench PRIVATE reach_db)
target_include_directories(reach_db_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)  # pg_test_server.hpp
target_compile_definitions(reach_db_bench PRIVATE REACH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
