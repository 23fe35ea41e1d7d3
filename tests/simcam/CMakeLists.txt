# The simulated cameras (issue 3): fault flags and checks (pure), then the live tests over real
# GigE Vision inside a private network namespace, then `planepose sim`'s usage errors.
planepose_test(test_simcam_options SOURCES test_simcam_options.cpp
               DEPS planepose::simcam planepose::config)
# The network-free RenderSource of the pipeline tests and bench's live figures.
planepose_test(test_render_source SOURCES test_render_source.cpp
               DEPS planepose::simcam planepose::config LABELS threaded)

# Its own main(): it enters a private network namespace (docs/network.md) while still
# single-threaded (planepose_live_test).
# Aravis (for the client in grab.cpp) comes through planepose::simcam.
planepose_live_test(test_simcam_live SOURCES test_simcam_live.cpp grab.cpp
                    DEPS planepose::simcam planepose::config planepose::imageio planepose_lcmtypes)

# Usage errors exit 2 with a message naming the flag, before any camera or renderer exists.
set(PP $<TARGET_FILE:planepose>)
set(CFG ${PROJECT_SOURCE_DIR}/config/paper-rig.yaml)
planepose_cli_exit2_cases(app_sim_exit2 COMMAND ${PP} sim --config ${CFG} CASES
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
    "seed|--seed -3|--seed"
    "drop_trigger_free_run|--drop-trigger cam2:10|only a camera on a trigger line"
    "drop_trigger_syntax|--drop-trigger cam2|--drop-trigger cam2: expected CAMERA:PERMIL"
    "drop_trigger_permil|--drop-trigger cam2:2000|PERMIL must be pulses missed per thousand"
    "trigger_jitter_free_run|--trigger-jitter-us 5|no camera of the rig is on a trigger line")
planepose_cli_test(app_sim_exit2_no_config EXIT 2 MATCH "--config" COMMAND ${PP} sim)
planepose_cli_test(app_sim_help MATCH "--pause CAMERA:START:LENGTH" COMMAND ${PP} sim --help)
planepose_cli_test(app_sim_help_lose MATCH "--lose CAMERA:START:LENGTH:PERMIL" COMMAND ${PP} sim --help)
planepose_cli_test(app_sim_help_trigger MATCH "--drop-trigger CAMERA:PERMIL" COMMAND ${PP} sim --help)
