# The planepose binary as a user runs it: exit codes, help texts, machine-readable output.
set(PP $<TARGET_FILE:planepose>)
set(SRC ${PROJECT_SOURCE_DIR})

planepose_cli_test(app_help MATCH "montecarlo.*run|run.*montecarlo" COMMAND ${PP} --help)
foreach(cmd run montecarlo spots)
  planepose_cli_test(app_help_${cmd} MATCH "--config FILE" COMMAND ${PP} ${cmd} --help)
endforeach()

# The version and the commit it was built from (cmake/version.cmake).
planepose_cli_test(app_version
  STDOUT_MATCH "^planepose [0-9]+\\.[0-9]+\\.[0-9]+ \\(commit [0-9A-Za-z._-]+\\)\n$"
  COMMAND ${PP} --version)

# Exit code 2 (not 1, not a crash) for bad usage and bad config, with the message.
planepose_cli_test(app_no_command EXIT 2 MATCH "usage: planepose" COMMAND ${PP})
planepose_cli_test(app_unknown_command EXIT 2 MATCH "frobnicate" COMMAND ${PP} frobnicate)

foreach(cfg paper-rig paper-sim hall-example)
  planepose_cli_test(app_check_config_${cfg}
                     COMMAND ${PP} run --config ${SRC}/config/${cfg}.yaml --check-config)
endforeach()

planepose_cli_test(app_exit2_missing_config EXIT 2 MATCH "/nonexistent.yaml"
                   COMMAND ${PP} run --config /nonexistent.yaml --check-config)
planepose_cli_test(app_exit2_bad_option EXIT 2 MATCH "--trials" COMMAND ${PP} montecarlo --trials)
planepose_cli_test(app_exit2_bad_number EXIT 2 MATCH "--trials"
                   COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials ten)
planepose_cli_test(app_exit2_bad_trajectory EXIT 2 MATCH "loop"
                   COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trajectory loop)

planepose_cli_test(app_montecarlo_json
  COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 2 --duration 1 --json
  STDOUT_MATCH "^\\{\"trials\":2,.*\"noise_3d_mm\":2\\.0,.*\"methods\":\\{\"PM\":\\{\"max\":\\{\"alpha_deg\":[^}]*\"z_mm\":[^}]*\\},\"rms\":.*\"predicted_rms\":.*\"PM-LS\":.*\"TM\":.*\\}\\}\n$")
planepose_cli_test(app_montecarlo_table MATCH "PM-LS.*TM.*paper Table 2"
                   COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 1 --duration 1)

# spots: exit 2 for a bad config, an unknown camera and a missing image, each with its message
# (the JSON and the image checks are in test_spots_cli).
planepose_cli_test(app_exit2_spots_missing_config EXIT 2 MATCH "/nonexistent.yaml"
                   COMMAND ${PP} spots --config /nonexistent.yaml --camera cam1 --image x.png)
planepose_cli_test(app_spots_unknown_camera EXIT 2 MATCH "no camera 'cam9'; cameras: cam1, cam2"
  COMMAND ${PP} spots --config ${SRC}/config/paper-rig.yaml --camera cam9 --image x.png)
planepose_cli_test(app_spots_missing_image EXIT 2 MATCH "/nonexistent.png: cannot open the image"
  COMMAND ${PP} spots --config ${SRC}/config/paper-rig.yaml --camera cam1 --image /nonexistent.png)
planepose_test(test_spots_cli SOURCES test_spots_cli.cpp DEPS planepose::imageio)
add_dependencies(test_spots_cli planepose)

# bench: the JSON of docs/cli.md with a baseline beside every figure (values are not asserted).
# Under TSan the replay figure is left out: it renders, records and replays 200 instants twice
# (54 s under TSan on 2 cores, 5 s in Release), and its threads are the replay's,
# which tests/record runs under TSan. Every other figure, the live pipeline's included, is there.
set(_bench_filter "")
if(PLANEPOSE_SANITIZE STREQUAL "thread")
  set(_bench_filter --filter "^(detect|solve|render|rate|live|record)")
endif()
planepose_cli_test(app_bench_json
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --json --min-time 0.01 --live-seconds 1 --replay-runs 1 ${_bench_filter}
  STDOUT_MATCH "^\\{\"results\":\\[\\{\"name\":\"detect_full_frame_ms\",\"value\":[0-9.e+-]+,\"unit\":\"ms\",\"baseline\":\"opencv_threshold_ccl_moments\",\"baseline_value\":[0-9.e+-]+,\"ratio\":[0-9.e+-]+\\},\\{\"name\":\"detect_tracking_ms\",\"value\":[0-9.e+-]+,\"unit\":\"ms\",\"baseline\":\"full_frame_detect\",[^}]*\\},\\{\"name\":\"solve_pm_us\",\"value\":[0-9.e+-]+,\"unit\":\"us\",\"baseline\":\"[a-z_]+\",\"baseline_value\":[0-9.e+-]+,\"ratio\":[0-9.e+-]+\\},\\{\"name\":\"solve_ml_us\",\"value\":[0-9.e+-]+,\"unit\":\"us\",\"baseline\":\"pm_on_the_same_spots\",[^}]*\\},\\{\"name\":\"render_frames_per_s\".*\\]\\}\n$")
# --filter picks figures (each with its baseline); --run runs one benchmark untimed (callgrind).
planepose_cli_test(app_bench_filter
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --json --min-time 0.01 --filter detect_tracking
  STDOUT_MATCH "^\\{\"results\":\\[\\{\"name\":\"detect_tracking_ms\",\"value\":[0-9.e+-]+,[^]]*\\}\\]\\}\n$")
planepose_cli_test(app_bench_run_once
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --run detect_full_frame --iterations 2)
planepose_cli_test(app_exit2_bench_bad_filter EXIT 2 MATCH "nothing_like_it"
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --filter nothing_like_it)
planepose_cli_test(app_exit2_bench_bad_run EXIT 2 MATCH "frobnicate"
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --run frobnicate)
planepose_cli_test(app_exit2_bench_bad_replay_runs EXIT 2 MATCH "--replay-runs expects"
  COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --replay-runs 0)

# montecarlo's ML row and the bound (issue 7); design: JSON shape and exit 2 on a bad range.
planepose_cli_test(app_montecarlo_ml_json
  COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 1 --duration 1 --no-predict --json
  STDOUT_MATCH "\"crlb_rms\":\\{\"alpha_deg\":[0-9.e+-]+,.*\"ML\":\\{\"max\":.*\"nees_mean\":[0-9.e+-]+,\"within_3sigma\":\\{\"alpha_deg\":")
planepose_cli_test(app_help_design MATCH "--config FILE" COMMAND ${PP} design --help)
planepose_cli_test(app_design_json
  COMMAND ${PP} design --config ${SRC}/config/paper-rig.yaml --alpha-deg -30:30 --beta-deg -40:40 --steps 3 --json
  STDOUT_MATCH "^\\{\"config\":\"[^\"]+\",\"poses\":9,\"noise_px\":[0-9.e+-]+,\"noise_3d_mm\":0\\.0,\"crlb\":\\{\"rms\":\\{\"alpha_deg\":[0-9.e+-]+,[^}]*\\},\"worst\":\\{[^}]*\\},\"unobservable\":[0-9]+\\},\"spots_expected\":16,\"all_spots_fraction\":[0-9.e+-]+,\"spots\":\\[\\{\"label\":\"[AB][0-9][+-]\",\"lost_fraction\":[0-9.e+-]+,\"where\":\\[\\{\"loss\":\"[a-z_-]+\",.*\\]\\}\n$")
planepose_cli_test(app_exit2_design_bad_range EXIT 2 MATCH "--alpha-deg: expected LO:HI"
  COMMAND ${PP} design --config ${SRC}/config/paper-rig.yaml --alpha-deg 10:x)
