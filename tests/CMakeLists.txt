find_package(GTest REQUIRED)
# The tests' own code at -O1 in the Release build. What they measure runs in the libraries, built
# at the build's own level; -O3 on the ~60 test files (gtest, Eigen and JSON templates) cost a
# third of their compile time and nothing the tests check. The sanitizer builds are at -O1 anyway.
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O1)
endif()
include(GoogleTest)

# planepose_test(NAME SOURCES a.cpp b.cpp DEPS planepose::x ... [LABELS l ...])
# LABELS threaded: the threaded tests (scripts/test --threaded runs only these under TSan).
# LABELS live: the tests that run real sockets in a private network namespace (simulated
# cameras, LCM multicast, the whole chain; `ctest -L live`). ctest -L matches labels as regular
# expressions: a test that is both carries one label, live_threaded (gtest_discover_tests cannot
# pass a list of labels).
#
# ONE_PROCESS_SUITES Suite ...: the tests of each such suite share something costly that the
# suite makes once per process (test_record's recorded real-time run), so ctest runs each suite
# as one entry, named after it, in one process, instead of one process per test each making it
# anew. Any test of the suite failing fails the entry (gtest's output names it); a skip inside
# also fails it, since one skip must not hide the others' results, and so does a suite name that
# selects no test.
function(planepose_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS;ONE_PROCESS_SUITES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main
                                        nlohmann_json::nlohmann_json)
  # Shared test helpers: "support/rigs.hpp", "support/json.hpp", ...
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PLANEPOSE_BINARY="$<TARGET_FILE:planepose>")
  # A GTEST_SKIP is reported as skipped, never as passed (scripts/test counts skips).
  set(props TIMEOUT 600 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  if(ARG_LABELS)
    list(APPEND props LABELS "${ARG_LABELS}")
  endif()
  set(filter "")
  foreach(suite ${ARG_ONE_PROCESS_SUITES})
    list(APPEND filter "${suite}.*")
    add_test(NAME ${suite} COMMAND ${name} --gtest_filter=${suite}.*)
    # A skip fails it, and so does a filter that selects nothing (gtest then exits 0).
    # COST: started before the cheap tests (ctest runs the costliest first when it has no
    # timings, as on a fresh clone): declared last, RecordedRun (100 s under TSan) otherwise
    # started among the serial live tests at the end, with one core idle beside it.
    set_tests_properties(${suite} PROPERTIES TIMEOUT 900 COST 1000 FAIL_REGULAR_EXPRESSION
                                  "\\[  SKIPPED \\];\\] 0 tests from 0 test suites ran")
    if(ARG_LABELS)
      set_tests_properties(${suite} PROPERTIES LABELS "${ARG_LABELS}")
    endif()
  endforeach()
  if(filter)
    list(JOIN filter ":" filter)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${filter}" PROPERTIES ${props})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
  endif()
endfunction()

# planepose_cli_test(NAME [EXIT N] [MATCH REGEX] [STDOUT_MATCH REGEX] [CONTAINS TEXT] [LABELS l ...]
#                    COMMAND ...)
# A command as a user runs it, checked for its exit code (default 0) and, where given, its output
# (support/expect_cli.cmake): the exit code always counts, also where the output is matched.
function(planepose_cli_test name)
  cmake_parse_arguments(ARG "" "EXIT;MATCH;STDOUT_MATCH;CONTAINS" "COMMAND;LABELS" ${ARGN})
  if(NOT ARG_COMMAND)
    message(FATAL_ERROR "planepose_cli_test(${name}): no COMMAND")
  endif()
  if(NOT DEFINED ARG_EXIT)
    set(ARG_EXIT 0)
  endif()
  set(defs -DEXIT=${ARG_EXIT})
  if(DEFINED ARG_MATCH)
    list(APPEND defs "-DMATCH=${ARG_MATCH}")
  endif()
  if(DEFINED ARG_CONTAINS)
    list(APPEND defs "-DCONTAINS=${ARG_CONTAINS}")
  endif()
  if(DEFINED ARG_STDOUT_MATCH)
    list(APPEND defs "-DSTDOUT_MATCH=${ARG_STDOUT_MATCH}")
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} ${defs} -P
                                ${PROJECT_SOURCE_DIR}/tests/support/expect_cli.cmake -- ${ARG_COMMAND})
  if(ARG_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()

# planepose_live_test(NAME SOURCES a.cpp DEPS ... [TIMEOUT S] [LABEL l] [DEFINITIONS D=V ...]
#                     [FIXTURES_REQUIRED F])
# A test program with its own main(): it enters a private network namespace (docs/network.md)
# while still single-threaded, so each test process (one per test) gets its own loopback with
# 127.0.0.1 and 127.0.0.2; a test that cannot create the namespace is reported as skipped, with
# the reason. RUN_SERIAL: the simulated rig, the daemon and their clients take most of the 2-core
# machine, and beside other tests the completeness figures (99% of the instants) would measure
# the machine; other tests' SCHED_RR threads (a realtime pipeline) can also keep a listener off
# the CPU until its socket buffer overflows. LABEL defaults to live; TIMEOUT to 120 s.
function(planepose_live_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;LABEL;FIXTURES_REQUIRED" "SOURCES;DEPS;DEFINITIONS"
                        ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  if(NOT ARG_LABEL)
    set(ARG_LABEL live)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} planepose_test_netns GTest::gtest GTest::gmock
                                        nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PLANEPOSE_BINARY="$<TARGET_FILE:planepose>"
                                             ${ARG_DEFINITIONS})
  add_dependencies(${name} planepose)
  set(fixtures "")
  if(ARG_FIXTURES_REQUIRED)
    set(fixtures FIXTURES_REQUIRED ${ARG_FIXTURES_REQUIRED})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL TRUE
                                  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" LABELS ${ARG_LABEL}
                                  ${fixtures})
endfunction()

# planepose_cli_exit2_cases(PREFIX COMMAND ... CASES "name|args|expected" ...)
# Usage errors: for each case, COMMAND with its args exits 2 and prints `expected`; the test is
# PREFIX_name.
function(planepose_cli_exit2_cases prefix)
  cmake_parse_arguments(ARG "" "" "COMMAND;CASES" ${ARGN})
  foreach(case ${ARG_CASES})
    string(REPLACE "|" ";" parts "${case}")
    list(GET parts 0 name)
    list(GET parts 1 args)
    list(GET parts 2 expected)
    separate_arguments(args UNIX_COMMAND "${args}")
    planepose_cli_test(${prefix}_${name} EXIT 2 CONTAINS "${expected}"
                       COMMAND ${ARG_COMMAND} ${args})
  endforeach()
endfunction()

# A private network namespace for the tests that run GigE Vision or LCM multicast (docs/network.md),
# and the watch on the machine's own stalls that those tests take part of their judgement from.
add_library(planepose_test_netns STATIC support/netns.cpp support/host_stalls.cpp)
target_include_directories(planepose_test_netns PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(planepose_test_netns PUBLIC Threads::Threads)

add_subdirectory(core)
add_subdirectory(timebase)
add_subdirectory(ring)
add_subdirectory(image)
add_subdirectory(geometry)
add_subdirectory(rig)
add_subdirectory(solver)
add_subdirectory(associate)
add_subdirectory(config)
add_subdirectory(trajectory)
add_subdirectory(rates)
add_subdirectory(client)
add_subdirectory(study)
add_subdirectory(report)
add_subdirectory(render)
add_subdirectory(imageio)
add_subdirectory(pipeline)
add_subdirectory(simcam)
add_subdirectory(acquire)
add_subdirectory(calib)
add_subdirectory(apps)
add_subdirectory(lcm)
add_subdirectory(lcmio)
add_subdirectory(e2e)
add_subdirectory(record)
add_subdirectory(examples)
