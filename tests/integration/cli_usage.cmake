# Every sub-command's usage errors have the documented form: `reach: error [cli.usage]: ...` on
# stderr and exit status 2, whatever CLI11 would have exited with; --help and --version exit 0.
# Two outputs of `reach calibrate` that would land on one file are a usage error too, refused
# before anything is written.
set(work "${CMAKE_CURRENT_BINARY_DIR}/cli_usage")
file(REMOVE_RECURSE "${work}")
file(MAKE_DIRECTORY "${work}")
# One case a line, its words separated by '|' (a CMake list would flatten them).
set(cases
  "eval|--windw|2"
  "speed|--sigma|2"
  "speed|--sigma"
  "arm|--follow"
  "cohort|--subjects|2|--bogus"
  "experiment|--subjects"
  "calibrate|--window"
  "no-such-command"
  "serve|--bogus|1"
  "serve|--port"
  "calibrate|--quiet|--model-out|${work}/s3.json|--recording-out|${work}/s3"
  "calibrate|--quiet|--recording|${work}/s3.json|--model-out|${work}/s3.json")
foreach(c IN LISTS cases)
  string(REPLACE "|" " " shown "${c}")
  string(REPLACE "|" ";" words "${c}")
  execute_process(COMMAND "${REACH}" ${words} WORKING_DIRECTORY "${work}"
                  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 2 OR NOT err MATCHES "^reach: error \\[cli\\.usage\\]: ")
    message(FATAL_ERROR "reach ${shown}: exit ${rc}, stderr: ${err}")
  endif()
  message(STATUS "reach ${shown}: ${err}")
endforeach()
file(GLOB left "${work}/*")
if(left)
  message(FATAL_ERROR "refused runs wrote files: ${left}")
endif()
foreach(c "--help" "--version" "eval|--help")
  string(REPLACE "|" ";" words "${c}")
  execute_process(COMMAND "${REACH}" ${words} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "reach ${c}: exit ${rc}: ${err}")
  endif()
endforeach()
file(REMOVE_RECURSE "${work}")
