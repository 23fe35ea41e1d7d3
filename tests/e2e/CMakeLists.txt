# The whole chain as on a test stand (issue 5): sim -> run -> listen in a private network
# namespace. Its own main() enters the namespace while single-threaded; RUN_SERIAL because the
# three processes take most of the 2-core machine.
planepose_live_test(test_live SOURCES test_live.cpp DEPS planepose::simcam planepose_lcmtypes PkgConfig::LCM)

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
