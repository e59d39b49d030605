cmake_minimum_required(VERSION 3.25)
project(ssvep_reach VERSION 0.1.0 DESCRIPTION "SSVEP brain-controlled robot reaching" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(REACH_BUILD_TESTS "Build the tests" ON)
option(REACH_BUILD_BENCH "Build the benchmarks" ON)
option(REACH_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(REACH_SANITIZE_THREAD "Build with the thread sanitizer" OFF)
option(REACH_FUZZ "Build the libFuzzer targets into <build>/fuzz (clang only; scripts/run-fuzz)" OFF)

# ccache hashes paths under the source tree relative to it (and not the build directory), so a
# fresh clone or worktree of sources the cache has seen compiles from the cache. Absolute paths
# passed as macros (-DREACH_SOURCE_DIR=...) stay in the hash, so no object carries another
# tree's path.
find_program(CCACHE_PROGRAM ccache)
find_program(ENV_PROGRAM env)
if(CCACHE_PROGRAM AND ENV_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      "${ENV_PROGRAM}" "CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}" "CCACHE_NOHASHDIR=1" "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Designated initializers leave the members they do not name at their defaults on purpose;
# GCC 12's -Wextra would warn about each of them.
add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(REACH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(REACH_SANITIZE_THREAD)
  if(REACH_SANITIZE)
    message(FATAL_ERROR "REACH_SANITIZE_THREAD and REACH_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(REACH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "REACH_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Coverage instrumentation and ASan/UBSan in every library; only the targets link libFuzzer.
  # UBSan findings abort, so the fuzzer reports them as crashes.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(BIOSIG REQUIRED IMPORTED_TARGET libbiosig)

if(EXISTS ${PROJECT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)   # reach_sim: the UR5 in Bullet, its controller and robot adapters
endif()
if(EXISTS ${PROJECT_SOURCE_DIR}/db/CMakeLists.txt)
  add_subdirectory(db)    # reach_db: SQLite migrations, the store and its writer thread
endif()
add_subdirectory(server)
option(REACH_BUILD_WEB "Build the browser client in web/ (needs node and npm)" ON)
if(REACH_BUILD_WEB)
  add_subdirectory(web)   # reach_web: npm ci + tsc + vite build -> ${CMAKE_BINARY_DIR}/web
endif()
if(REACH_FUZZ)
  add_subdirectory(tests/fuzz ${CMAKE_BINARY_DIR}/fuzz-targets)
endif()

if(REACH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(REACH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
