# The simulated cameras (issue 3): fault flags and checks (pure), then the live tests over real
# GigE Vision inside a private network namespace, then `planepose sim`'s usage errors.
planepose_test(test_simcam_options SOURCES test_simcam_options.cpp
               DEPS planepose::simcam planepose::config)
# The network-free RenderSource of the pipeline tests and bench's live figures.
planepose_test(test_render_source SOURCES test_render_source.cpp
               DEPS planepose::simcam planepose::config LABELS threaded)

# Its own main(): it enters a private network namespace (docs/network.md) while still
# single-threaded, so each test process (gtest_discover_tests runs one per test) gets its own
# loopback with 127.0.0.1 and 127.0.0.2 and can run beside the others. A test that cannot
# create the namespace is reported as skipped, with the reason.
add_executable(test_simcam_live test_simcam_live.cpp grab.cpp)
# Aravis (for the client in grab.cpp) comes through planepose::simcam.
target_link_libraries(test_simcam_live PRIVATE planepose::simcam planepose::config
                                               planepose::imageio planepose_lcmtypes
                                               planepose_test_netns GTest::gtest GTest::gmock)
target_compile_definitions(test_simcam_live PRIVATE PLANEPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    PLANEPOSE_BINARY="$<TARGET_FILE:planepose>")
add_dependencies(test_simcam_live planepose)
# RUN_SERIAL: the simulated rig takes about a core of the 2-core machine; beside other tests
# the acceptance numbers (99% of the instants) would measure the machine, not the simulator.
gtest_discover_tests(test_simcam_live DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                LABELS live)

# Usage errors exit 2 with a message naming the flag, before any camera or renderer exists.
set(PP $<TARGET_FILE:planepose>)
set(CFG ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml)
foreach(case
    "pause|--pause cam9:1:1|--pause cam9:1:1: no camera"
    "pause_syntax|--pause cam1-1|--pause cam1-1: expected CAMERA:START:LENGTH"
    "freeze_length|--freeze cam1:1:0|--freeze cam1:1:0: LENGTH"
    "freeze_overlap|--freeze cam1:1:2 --freeze cam1:2:2|overlaps --freeze cam1:1:2"
    "lose_syntax|--lose cam1:1:2|--lose cam1:1:2: expected CAMERA:START:LENGTH:PERMIL"
    "lose_camera|--lose cam9:1:2:5|--lose cam9:1:2:5: no camera"
    "lose_permil|--lose cam1:1:2:1001|--lose cam1:1:2:1001: PERMIL must be packets lost per thousand"
    "lose_overlap|--lose cam2:1:2:5 --lose cam2:2:2:5|overlaps --lose cam2:1:2"
    "lose_no_value|--lose|--lose expects CAMERA:START:LENGTH:PERMIL"
    "lost_packets|--lost-packets 1001|--lost-packets"
    "lost_packets_word|--lost-packets many|--lost-packets"
    "duration|--duration 0|--duration"
    "seed|--seed -3|--seed")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 args)
  list(GET parts 2 expected)
  separate_arguments(args UNIX_COMMAND "${args}")
  planepose_cli_test(app_sim_exit2_${name} EXIT 2 CONTAINS "${expected}"
                     COMMAND ${PP} sim --config ${CFG} ${args})
endforeach()
planepose_cli_test(app_sim_exit2_no_config EXIT 2 MATCH "--config" COMMAND ${PP} sim)
planepose_cli_test(app_sim_help MATCH "--pause CAMERA:START:LENGTH" COMMAND ${PP} sim --help)
planepose_cli_test(app_sim_help_lose MATCH "--lose CAMERA:START:LENGTH:PERMIL" COMMAND ${PP} sim --help)
