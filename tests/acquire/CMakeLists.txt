# AravisSource (issue 5): its option checks (pure), then the live tests against the simulated
# cameras (planepose::simcam) over real GigE Vision inside a private network namespace.
planepose_test(test_acquire_options SOURCES test_acquire_options.cpp DEPS planepose::acquire)

# Its own main(): it enters a private network namespace (docs/network.md) while still
# single-threaded, so each test process gets its own loopback with 127.0.0.1 and 127.0.0.2. A
# test that cannot create the namespace is reported as skipped, with the reason.
add_executable(test_acquire_live test_acquire_live.cpp)
target_link_libraries(test_acquire_live PRIVATE planepose::acquire planepose::simcam
                                                planepose::config planepose_test_netns
                                                GTest::gtest GTest::gmock)
target_compile_definitions(test_acquire_live PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# RUN_SERIAL: the simulated rig and the source take about a core of the 2-core machine; beside
# other tests the completeness figure (99% of the instants) would measure the machine.
gtest_discover_tests(test_acquire_live DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS live)
