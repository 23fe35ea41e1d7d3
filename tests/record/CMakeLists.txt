# Recording and replay (issue 6): in process on rendered frames, and end to end (sim -> run
# --record -> run --replay, lcm-logplayer -> listen) in a private network namespace.
planepose_test(test_record SOURCES test_record.cpp
               DEPS planepose::record planepose::simcam planepose::config planepose::trajectory
                    PkgConfig::XXHASH
               ONE_PROCESS_SUITES RecordedRun)

add_executable(test_record_live test_record_live.cpp)
target_link_libraries(test_record_live PRIVATE planepose::imageio planepose_test_netns GTest::gtest
                                               nlohmann_json::nlohmann_json)
target_include_directories(test_record_live PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_record_live PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    PLANEPOSE_BINARY="$<TARGET_FILE:planepose>")
add_dependencies(test_record_live planepose)
# Live tests (the name starts with Live): RUN_SERIAL, as tests/e2e.
gtest_discover_tests(test_record_live DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS live)

# Bad input through the binary: exit 2 with the file named.
set(PP $<TARGET_FILE:planepose>)
planepose_cli_test(record_exit2_replay_missing EXIT 2 MATCH "/nonexistent: no such recording"
  COMMAND ${PP} run --config ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml --replay /nonexistent --no-publish)
planepose_cli_test(record_exit2_bad_speed EXIT 2 MATCH "--speed: expected realtime, max or a factor"
  COMMAND ${PP} run --config ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml --replay /tmp --speed fast)
