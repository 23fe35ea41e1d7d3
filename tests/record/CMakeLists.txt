# Recording and replay (issue 6): in process on rendered frames, and end to end (sim -> run
# --record -> run --replay, lcm-logplayer -> listen) in a private network namespace.
planepose_test(test_record SOURCES test_record.cpp
               DEPS planepose::record planepose::simcam planepose::config planepose::trajectory
                    PkgConfig::XXHASH planepose_lcmtypes_legacy
               ONE_PROCESS_SUITES RecordedRun)

# Live tests (the name starts with Live).
planepose_live_test(test_record_live SOURCES test_record_live.cpp
                    DEPS planepose::imageio planepose::record
                    TIMEOUT 180)

# Bad input through the binary: exit 2 with the file named.
set(PP $<TARGET_FILE:planepose>)
planepose_cli_test(record_exit2_replay_missing EXIT 2 MATCH "/nonexistent: no such recording"
  COMMAND ${PP} run --config ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml --replay /nonexistent --no-publish)
planepose_cli_test(record_exit2_bad_speed EXIT 2 MATCH "--speed: expected realtime, max or a factor"
  COMMAND ${PP} run --config ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml --replay /tmp --speed fast)
