# The planepose binary as a user runs it: exit codes, help texts, machine-readable output.
set(PP $<TARGET_FILE:planepose>)
set(SRC ${PROJECT_SOURCE_DIR})

add_test(NAME app_help COMMAND ${PP} --help)
set_tests_properties(app_help PROPERTIES PASS_REGULAR_EXPRESSION "montecarlo.*run|run.*montecarlo")
foreach(cmd run montecarlo)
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

# bench: the JSON of DESIGN §4 with a baseline beside every figure (values are not asserted).
add_test(NAME app_bench_json COMMAND ${PP} bench --config ${SRC}/config/paper-rig.yaml --json --min-time 0.01)
set_tests_properties(app_bench_json PROPERTIES PASS_REGULAR_EXPRESSION
  "^\\{\"results\":\\[\\{\"name\":\"solve_pm_us\",\"value\":[0-9.e+-]+,\"unit\":\"us\",\"baseline\":\"[a-z_]+\",\"baseline_value\":[0-9.e+-]+,\"ratio\":[0-9.e+-]+\\},\\{\"name\":\"render_frames_per_s\".*\\]\\}\n$")
