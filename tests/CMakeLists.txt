find_package(GTest REQUIRED)
include(GoogleTest)

# Under the sanitizers the test programs themselves compile at -O0: they are instrumented as
# much (more: nothing is optimised away), the code under test keeps the preset's -O1, and the
# compile of a test file takes about half as long.
function(reach_sanitized_test_code target)
  if(REACH_SANITIZE OR REACH_SANITIZE_THREAD)
    target_compile_options(${target} PRIVATE -O0)
  endif()
endfunction()

# reach_test(NAME SOURCES... LIBS... LABELS...): one gtest binary, its cases
# discovered into CTest with the given labels (unit, integration, needs_data, slow).
# COST: the seconds a slow binary's tests take, so that `ctest -j` starts them first on a fresh
# build (with no timings of its own yet) rather than leaving them to the end.
function(reach_test name)
  cmake_parse_arguments(T "" "COST" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  reach_sanitized_test_code(${name})
  target_compile_definitions(${name} PRIVATE
    REACH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    REACH_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
  # gtest_discover_tests(PROPERTIES LABELS a;b) keeps only the first label, so the labels
  # are applied after discovery by a CTest include file.
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    TEST_LIST ${name}_TESTS)
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  set(cost "")
  if(T_COST)
    set(cost " COST ${T_COST}")
  endif()
  file(WRITE ${labels_file}
    "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${T_LABELS}\"${cost})\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
endfunction()

# Modules register their own tests in tests/<module>_tests.cmake (reach_test is visible there).
file(GLOB module_test_files ${CMAKE_CURRENT_SOURCE_DIR}/*_tests.cmake)
foreach(f ${module_test_files})
  include(${f})
endforeach()

# --- core (no data needed) ---
reach_test(test_core
  SOURCES unit/test_errors.cpp unit/test_filter.cpp unit/test_cca.cpp unit/test_psd.cpp
          unit/test_itr.cpp unit/test_decoders.cpp unit/test_online.cpp unit/test_golden.cpp
          unit/test_cca_sums.cpp
  LIBS reach_core nlohmann_json::nlohmann_json
  LABELS unit)

# --- recording readers ---
reach_test(test_eeg
  SOURCES unit/test_eeg_readers.cpp unit/test_biosig_writer.cpp
  LIBS reach_eeg PkgConfig::MATIO
  LABELS unit)
reach_test(test_exo_data
  SOURCES integration/test_exo_data.cpp
  LIBS reach_eeg
  LABELS "integration;needs_data")
reach_test(test_online_exo
  SOURCES integration/test_online_exo.cpp
  LIBS reach_eeg reach_core
  LABELS "integration;needs_data")

# --- offline evaluation on the real data set ---
reach_test(test_eval
  SOURCES unit/test_offline_eval.cpp
  LIBS reach_eval PkgConfig::MATIO
  LABELS unit)
reach_test(test_eval_data
  SOURCES integration/test_eval_published.cpp
  LIBS reach_eval
  LABELS "integration;needs_data;slow")

# --- the command-line program and the deployment files ---
add_test(NAME cli.eval_json_on_dataset
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_eval.cmake)
set_tests_properties(cli.eval_json_on_dataset PROPERTIES LABELS "integration;needs_data")
add_test(NAME cli.usage_errors_exit_2_in_the_documented_form
  COMMAND ${CMAKE_COMMAND} -DREACH=$<TARGET_FILE:reach> -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_usage.cmake)
set_tests_properties(cli.usage_errors_exit_2_in_the_documented_form PROPERTIES LABELS "unit")
# The READMEs' fenced sh blocks, run as printed (outputs compared where a README shows them),
# and the README's deterministic figures recomputed with the commands it names beside them.
add_test(NAME readme.commands
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/readme_commands.py $<TARGET_FILE:reach> ${PROJECT_SOURCE_DIR})
set_tests_properties(readme.commands PROPERTIES LABELS "integration" TIMEOUT 900 COST 15)
add_test(NAME readme.numbers
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/readme_commands.py $<TARGET_FILE:reach> ${PROJECT_SOURCE_DIR} --numbers)
set_tests_properties(readme.numbers PROPERTIES LABELS "integration;needs_data;slow" TIMEOUT 900 COST 60)
add_test(NAME deploy.docker_compose_config
  COMMAND docker-compose -f ${PROJECT_SOURCE_DIR}/docker-compose.yml config -q)
set_tests_properties(deploy.docker_compose_config PROPERTIES LABELS "unit")
add_test(NAME deploy.docker_compose_cluster
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/compose_cluster.py ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.docker_compose_cluster PROPERTIES LABELS "unit")
