# Runs one command and checks its exit code and, optionally, its output: the command-line tests'
# runner (planepose_cli_test in tests/CMakeLists.txt). ctest's PASS_REGULAR_EXPRESSION alone
# ignores the exit code, so a process that printed the right text and then crashed would pass.
#
#   cmake -DEXIT=N [-DMATCH=REGEX] [-DSTDOUT_MATCH=REGEX] -P expect_cli.cmake -- COMMAND ARGS...
#
#   EXIT          the exit code expected (a crash or a timeout never matches)
#   MATCH         a regular expression (CMake's, as PASS_REGULAR_EXPRESSION) that stdout and
#                 stderr together, in the order written, must match
#   STDOUT_MATCH  one that stdout alone must match (machine-readable output: nothing else there)
#   CONTAINS      a text (not a pattern) that stdout and stderr together must contain
if(NOT DEFINED EXIT)
  message(FATAL_ERROR "expect_cli: -DEXIT=N is required")
endif()
set(cmd)
set(after_separator FALSE)
math(EXPR last "${CMAKE_ARGC} - 1")
foreach(i RANGE 0 ${last})
  if(after_separator)
    string(REPLACE ";" "\\;" arg "${CMAKE_ARGV${i}}")  # one argument, even with a ';'
    list(APPEND cmd "${arg}")
  elseif(CMAKE_ARGV${i} STREQUAL "--")
    set(after_separator TRUE)
  endif()
endforeach()
if(NOT cmd)
  message(FATAL_ERROR "expect_cli: no command after --")
endif()

if(DEFINED STDOUT_MATCH)
  execute_process(COMMAND ${cmd} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  set(all "${out}${err}")
else()
  execute_process(COMMAND ${cmd} RESULT_VARIABLE rc OUTPUT_VARIABLE all ERROR_VARIABLE all)
endif()
# The output first, so that a failure shows what the command said.
message("${all}")
message("expect_cli: exit code ${rc}")
set(problems)
if(NOT rc STREQUAL "${EXIT}")
  list(APPEND problems "exit code ${rc}, expected ${EXIT}")
endif()
if(DEFINED MATCH AND NOT all MATCHES "${MATCH}")
  list(APPEND problems "the output does not match: ${MATCH}")
endif()
if(DEFINED CONTAINS)
  string(FIND "${all}" "${CONTAINS}" found_at)
  if(found_at EQUAL -1)
    list(APPEND problems "the output does not contain: ${CONTAINS}")
  endif()
endif()
if(DEFINED STDOUT_MATCH AND NOT out MATCHES "${STDOUT_MATCH}")
  list(APPEND problems "stdout does not match: ${STDOUT_MATCH}")
endif()
if(problems)
  list(JOIN problems "; " text)
  message(FATAL_ERROR "expect_cli: ${text}")
endif()
