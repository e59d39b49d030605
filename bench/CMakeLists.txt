# reach_bench: Google Benchmark timings of the online decision step and its parts.
# `make bench` (scripts/run-bench) runs it and prints the medians as 'name: value unit'.
find_package(benchmark REQUIRED)

add_executable(reach_bench bench_core.cpp)
target_link_libraries(reach_bench PRIVATE reach_core benchmark::benchmark)

# Modules add their own benchmark executables in bench/<module>_bench.cmake.
file(GLOB module_bench_files ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cmake)
foreach(f ${module_bench_files})
  include(${f})
endforeach()
