# The LCM edge (src/lcmio): conversions and the figures of `planepose listen` (pure), the
# no-allocation promise of LcmPublisher::on_pose, and the live tests over real multicast.
planepose_test(test_lcmio SOURCES test_lcmio.cpp DEPS planepose::lcmio planepose::study)
target_include_directories(test_lcmio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# Their own main(): each test process enters a private network namespace (loopback with a
# multicast route) while still single-threaded, so LCM's udpm multicast stays on the machine and
# the test processes cannot hear each other; a test that cannot create the namespace is
# reported as skipped, with the reason. RUN_SERIAL, as every live test: what they assert does not
# depend on the load (rates and errors come from the messages' utimes; latency has a lower bound
# only), but every message must arrive, and a listener kept off the CPU loses datagrams once its
# socket buffer is full. Beside them in a CI run, TSan's app_bench_json ran its pipeline stages
# at SCHED_RR (as the daemon does, with live cameras) on both cores, and the listener of
# PublisherToListenerWithTruth lost 10 of 200 poses and 8 of 205 truths.
find_program(PLANEPOSE_LCM_LOGGER lcm-logger DOC "lcm-logger from liblcm-bin")
if(NOT PLANEPOSE_LCM_LOGGER)
  set(PLANEPOSE_LCM_LOGGER "")
endif()
planepose_live_test(test_lcmio_live SOURCES test_lcmio_live.cpp
                    DEPS planepose::lcmio planepose::report LABEL live_threaded
                    DEFINITIONS LCM_LOGGER="${PLANEPOSE_LCM_LOGGER}")

# Replaces the global allocation functions to count them.
add_executable(test_lcmio_alloc test_lcmio_alloc.cpp)
target_include_directories(test_lcmio_alloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(test_lcmio_alloc PRIVATE planepose::lcmio planepose_test_netns GTest::gtest)
gtest_discover_tests(test_lcmio_alloc DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS threaded)

# Usage errors exit 2 with a message naming the option, before LCM is touched.
set(_listen $<TARGET_FILE:planepose>)
planepose_cli_exit2_cases(app_listen_exit2 COMMAND ${_listen} listen CASES
    "duration_zero|--duration 0|--duration expects a number of seconds > 0"
    "duration_word|--duration soon|--duration"
    "channel_regex|--channel PLANEPOSE_.*|--channel expects a channel name"
    "channel_health|--channel PLANEPOSE_HEALTH|is the health channel"
    "channel_truth|--truth --channel PLANEPOSE_TRUTH|is the truth channel"
    "channel_rig|--channel PLANEPOSE_RIG|is the rig channel"
    "unknown_option|--rate 5|unknown option --rate"
    "positional|PLANEPOSE_POSE|unexpected argument"
    "missing_config|--config /nonexistent/rig.yaml|/nonexistent/rig.yaml")
planepose_cli_test(app_listen_help
  MATCH "planepose listen \\[--config FILE\\] \\[--channel C\\] \\[--truth\\]"
  COMMAND ${_listen} listen --help)

# The Java classes (lcm-spy) decode what the conversions produce: tests/lcm's DecodeCheck on
# this library's bytes.
if(TARGET planepose_lcmtypes_java AND TARGET lcm_types_decode_check)
  get_target_property(_jar planepose_lcmtypes_java PLANEPOSE_JAR_FILE)
  add_executable(lcmio_write_samples write_samples.cpp)
  target_include_directories(lcmio_write_samples PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_link_libraries(lcmio_write_samples PRIVATE planepose::lcmio)
  set(_samples ${CMAKE_CURRENT_BINARY_DIR}/samples)
  add_test(NAME lcmio_samples_encode COMMAND lcmio_write_samples ${_samples})
  add_test(NAME lcmio_java_decodes_publisher_bytes
           COMMAND ${PLANEPOSE_JAVA}
                   -cp ${PLANEPOSE_LCM_JAR}:${_jar}:${PROJECT_BINARY_DIR}/tests/lcm/decode_check
                   DecodeCheck ${_samples} pose_t spots_t health_t)
  set_tests_properties(lcmio_samples_encode PROPERTIES FIXTURES_SETUP lcmio_samples)
  set_tests_properties(lcmio_java_decodes_publisher_bytes PROPERTIES
                       FIXTURES_REQUIRED lcmio_samples TIMEOUT 120)

  # lcm-spy's window under Xvfb (test_lcm_spy_live.cpp). The Release build only: what it checks
  # is Java's (lcm-spy, our jar) and the bytes the publisher sends, which the sanitized builds'
  # publisher tests cover; two JVMs beside a sanitized publisher would only take CI time.
  if(NOT PLANEPOSE_SANITIZE)
    find_program(PLANEPOSE_XVFB Xvfb DOC "Xvfb (Debian package xvfb), the display of lcm-spy's test")
    if(NOT PLANEPOSE_XVFB)
      set(PLANEPOSE_XVFB "")
    endif()
    planepose_live_test(test_lcm_spy_live SOURCES test_lcm_spy_live.cpp
                        DEPS planepose::lcmio TIMEOUT 180
                        DEFINITIONS PLANEPOSE_XVFB="${PLANEPOSE_XVFB}"
                                    PLANEPOSE_JAVA="${PLANEPOSE_JAVA}"
                                    PLANEPOSE_SPY_CLASSPATH="${PLANEPOSE_TEST_SPY_CLASSPATH}"
                                    PLANEPOSE_BUILD_DIR="${PROJECT_BINARY_DIR}")
    target_include_directories(test_lcm_spy_live PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
    add_dependencies(test_lcm_spy_live lcm_types_decode_check)
  endif()
endif()
