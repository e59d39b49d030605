# What the `reach` command-line tests (cmake -P scripts, REACH = the binary) share: running a
# sub-command that must succeed, and one that must fail as a usage error.

# reach_ok(OUT_VAR ARG...): runs `reach ARG...`; the test fails with the exit status and stderr
# unless it exits 0. OUT_VAR gets its standard output.
function(reach_ok out_var)
  execute_process(COMMAND "${REACH}" ${ARGN} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " shown)
    message(FATAL_ERROR "reach ${shown} failed (${rc}): ${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()

# reach_usage_error(OPTION ARG...): `reach ARG...` must exit 2 (a usage error) with OPTION named
# on stderr.
function(reach_usage_error option)
  execute_process(COMMAND "${REACH}" ${ARGN} OUTPUT_QUIET ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 2 OR NOT err MATCHES "${option}")
    list(JOIN ARGN " " shown)
    message(FATAL_ERROR "reach ${shown}: exit ${rc}, expected 2 with ${option} named: ${err}")
  endif()
endfunction()
