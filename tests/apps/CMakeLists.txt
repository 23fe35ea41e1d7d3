# The planepose binary as a user runs it: exit codes, help texts, machine-readable output.
set(PP $<TARGET_FILE:planepose>)
set(SRC ${PROJECT_SOURCE_DIR})

add_test(NAME app_help COMMAND ${PP} --help)
set_tests_properties(app_help PROPERTIES PASS_REGULAR_EXPRESSION "montecarlo.*run|run.*montecarlo")
foreach(cmd run montecarlo spots)
  add_test(NAME app_help_${cmd} COMMAND ${PP} ${cmd} --help)
  set_tests_properties(app_help_${cmd} PROPERTIES PASS_REGULAR_EXPRESSION "--config FILE")
endforeach()

add_test(NAME app_no_command COMMAND ${PP})
set_tests_properties(app_no_command PROPERTIES WILL_FAIL TRUE)
add_test(NAME app_unknown_command COMMAND ${PP} frobnicate)
set_tests_properties(app_unknown_command PROPERTIES WILL_FAIL TRUE)

foreach(cfg paper-rig paper-sim hall-example)
  add_test(NAME app_check_config_${cfg} COMMAND ${PP} run --config ${SRC}/config/${cfg}.yaml --check-config)
endforeach()

# Exit code 2 (not 1, not a crash) for bad usage and bad config: the tests run a tiny shell.
add_test(NAME app_exit2_missing_config
         COMMAND sh -c "${PP} run --config /nonexistent.yaml --check-config; test $? -eq 2")
add_test(NAME app_exit2_bad_option COMMAND sh -c "${PP} montecarlo --trials; test $? -eq 2")
add_test(NAME app_exit2_bad_number
         COMMAND sh -c "${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials ten; test $? -eq 2")
add_test(NAME app_exit2_bad_trajectory
         COMMAND sh -c "${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trajectory loop; test $? -eq 2")

add_test(NAME app_montecarlo_json
         COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 2 --duration 1 --json)
set_tests_properties(app_montecarlo_json PROPERTIES PASS_REGULAR_EXPRESSION
  "^\\{\"trials\":2,.*\"noise_3d_mm\":2,.*\"methods\":\\{\"PM\":\\{\"max\":\\{\"alpha_deg\":[^}]*\"z_mm\":[^}]*\\},\"rms\":.*\"predicted_rms\":.*\"PM-LS\":.*\"TM\":.*\\}\\}\n$")
add_test(NAME app_montecarlo_table
         COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 1 --duration 1)
set_tests_properties(app_montecarlo_table PROPERTIES PASS_REGULAR_EXPRESSION "PM-LS.*TM.*paper Table 2")

# spots: exit 2 for a bad config, an unknown camera and a missing image, each with its message
# (the JSON and the image checks are in test_spots_cli).
add_test(NAME app_exit2_spots_missing_config
         COMMAND sh -c "${PP} spots --config /nonexistent.yaml --camera cam1 --image x.png; test $? -eq 2")
add_test(NAME app_spots_unknown_camera
         COMMAND sh -c "${PP} spots --config ${SRC}/config/paper-rig.yaml --camera cam9 --image x.png 2>&1; test $? -eq 2")
set_tests_properties(app_spots_unknown_camera PROPERTIES PASS_REGULAR_EXPRESSION "no camera 'cam9'; cameras: cam1, cam2")
add_test(NAME app_spots_missing_image
         COMMAND sh -c "${PP} spots --config ${SRC}/config/paper-rig.yaml --camera cam1 --image /nonexistent.png 2>&1; test $? -eq 2")
set_tests_properties(app_spots_missing_image PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent.png: cannot open the image")
planepose_test(test_spots_cli SOURCES test_spots_cli.cpp DEPS planepose::imageio)
add_dependencies(test_spots_cli planepose)

# bench: the JSON of DESIGN §4 with a baseline beside every figure (values are not asserted).
add_test(NAME app_bench_json COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --json --min-time 0.01
         --live-seconds 1)
set_tests_properties(app_bench_json PROPERTIES PASS_REGULAR_EXPRESSION
  "^\\{\"results\":\\[\\{\"name\":\"detect_full_frame_ms\",\"value\":[0-9.e+-]+,\"unit\":\"ms\",\"baseline\":\"opencv_threshold_ccl_moments\",\"baseline_value\":[0-9.e+-]+,\"ratio\":[0-9.e+-]+\\},\\{\"name\":\"detect_tracking_ms\",\"value\":[0-9.e+-]+,\"unit\":\"ms\",\"baseline\":\"full_frame_detect\",[^}]*\\},\\{\"name\":\"solve_pm_us\",\"value\":[0-9.e+-]+,\"unit\":\"us\",\"baseline\":\"[a-z_]+\",\"baseline_value\":[0-9.e+-]+,\"ratio\":[0-9.e+-]+\\},\\{\"name\":\"solve_ml_us\",\"value\":[0-9.e+-]+,\"unit\":\"us\",\"baseline\":\"pm_on_the_same_spots\",[^}]*\\},\\{\"name\":\"render_frames_per_s\".*\\]\\}\n$")
# --filter picks figures (each with its baseline); --run runs one benchmark untimed (callgrind).
add_test(NAME app_bench_filter
         COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --json --min-time 0.01 --filter detect_tracking)
set_tests_properties(app_bench_filter PROPERTIES PASS_REGULAR_EXPRESSION
  "^\\{\"results\":\\[\\{\"name\":\"detect_tracking_ms\",\"value\":[0-9.e+-]+,[^]]*\\}\\]\\}\n$")
add_test(NAME app_bench_run_once
         COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --run detect_full_frame --iterations 2)
add_test(NAME app_exit2_bench_bad_filter
         COMMAND sh -c "${PP} bench --config ${SRC}/config/paper-rig.yaml --filter nothing_like_it; test $? -eq 2")
add_test(NAME app_exit2_bench_bad_run
         COMMAND sh -c "${PP} bench --config ${SRC}/config/paper-rig.yaml --run frobnicate; test $? -eq 2")

# montecarlo's ML row and the bound (issue 7); design: JSON shape and exit 2 on a bad range.
add_test(NAME app_montecarlo_ml_json
         COMMAND ${PP} montecarlo --config ${SRC}/config/paper-sim.yaml --trials 1 --duration 1 --no-predict --json)
set_tests_properties(app_montecarlo_ml_json PROPERTIES PASS_REGULAR_EXPRESSION
  "\"crlb_rms\":\\{\"alpha_deg\":[0-9.e+-]+,.*\"ML\":\\{\"max\":.*\"nees_mean\":[0-9.e+-]+,\"within_3sigma\":\\{\"alpha_deg\":")
add_test(NAME app_help_design COMMAND ${PP} design --help)
set_tests_properties(app_help_design PROPERTIES PASS_REGULAR_EXPRESSION "--config FILE")
add_test(NAME app_design_json
         COMMAND ${PP} design --config ${SRC}/config/paper-rig.yaml --alpha-deg -30:30 --beta-deg -40:40 --steps 3 --json)
set_tests_properties(app_design_json PROPERTIES PASS_REGULAR_EXPRESSION
  "^\\{\"config\":\"[^\"]+\",\"poses\":9,\"noise_px\":[0-9.e+-]+,\"noise_3d_mm\":0,\"crlb\":\\{\"rms\":\\{\"alpha_deg\":[0-9.e+-]+,[^}]*\\},\"worst\":\\{[^}]*\\},\"unobservable\":[0-9]+\\},\"spots_expected\":16,\"all_spots_fraction\":[0-9.e+-]+,\"spots\":\\[\\{\"label\":\"[AB][0-9][+-]\",\"lost_fraction\":[0-9.e+-]+,\"where\":\\[\\{\"loss\":\"[a-z_-]+\",.*\\]\\}\n$")
add_test(NAME app_exit2_design_bad_range
         COMMAND sh -c "${PP} design --config ${SRC}/config/paper-rig.yaml --alpha-deg 10:x 2>&1; test $? -eq 2")
set_tests_properties(app_exit2_design_bad_range PROPERTIES PASS_REGULAR_EXPRESSION "--alpha-deg: expected LO:HI")
