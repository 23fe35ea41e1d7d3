# The whole chain as on a test stand (issue 5): sim -> run -> listen in a private network
# namespace. Its own main() enters the namespace while single-threaded; RUN_SERIAL because the
# three processes take most of the 2-core machine.
add_executable(test_live test_live.cpp)
target_link_libraries(test_live PRIVATE planepose_lcmtypes PkgConfig::LCM planepose_test_netns
                                        GTest::gtest nlohmann_json::nlohmann_json)
target_include_directories(test_live PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_live PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PLANEPOSE_BINARY="$<TARGET_FILE:planepose>")
add_dependencies(test_live planepose)
gtest_discover_tests(test_live DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS live)

# scripts/soak for 2 minutes (issue 19): the chain with faults, its summary's checks, exit 0.
# RUN_SERIAL as above; about 2.5 minutes (2 of measurement, start-up, the replay), so TIMEOUT
# 420 leaves room on a loaded machine. Its files go under test-tmp, which scripts/test empties.
# The Release build only: the soak's checks are those of the real daemon at the rig's 100 Hz
# (memory growth, latency, every instant accounted for); a sanitized daemon runs several
# times slower and its allocator keeps freed memory in quarantine, so it would measure the
# sanitizer. The sanitized builds run the same faults in the live tests (tests/e2e, simcam).
if(NOT PLANEPOSE_SANITIZE)
  add_test(NAME soak_2min
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/soak --minutes 2 --seed 1
                   --out ${CMAKE_BINARY_DIR}/test-tmp/soak --bin $<TARGET_FILE:planepose>)
  set_tests_properties(soak_2min PROPERTIES TIMEOUT 420 RUN_SERIAL TRUE LABELS "live;soak")
endif()
