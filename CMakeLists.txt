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

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra -Wpedantic)
if(REACH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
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

if(REACH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(REACH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
