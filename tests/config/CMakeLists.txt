planepose_test(test_config SOURCES test_config.cpp DEPS planepose::config)

# Mutated configuration files: every mutation is either loaded (and round-trips through the
# effective config) or refused with the file, line and key it broke; samples go through the CLI.
# In the Release and ASan+UBSan builds only: loading a file is single-threaded (yaml-cpp and the
# loader), so ThreadSanitizer has nothing to watch in it, and its 6,000 loads took ~3 minutes of
# the TSan build's test time.
if(NOT PLANEPOSE_SANITIZE STREQUAL "thread")
  planepose_test(test_config_mutation SOURCES test_config_mutation.cpp
                 DEPS planepose::config yaml-cpp)
  add_dependencies(test_config_mutation planepose)
endif()

# The daemon's systemd unit keeps its hardening: systemd-analyze's exposure rating of
# config/planepose.service (offline, from the file) at most 2.0 on its 0-10 scale (docs/security.md;
# the unit before hardening rated 9.3). systemd-analyze comes with the systemd package
# (scripts/setup); without it the test fails, it does not skip.
find_program(PLANEPOSE_SYSTEMD_ANALYZE systemd-analyze)
if(PLANEPOSE_SYSTEMD_ANALYZE)
  add_test(NAME config_service_unit_security
           COMMAND ${PLANEPOSE_SYSTEMD_ANALYZE} security --offline=true --threshold=20
                   ${PROJECT_SOURCE_DIR}/config/planepose.service)
else()
  add_test(NAME config_service_unit_security
           COMMAND ${CMAKE_COMMAND} -E echo "systemd-analyze not found (package systemd)")
  set_tests_properties(config_service_unit_security PROPERTIES WILL_FAIL TRUE)
endif()

# config/README.md's key tables against the schemas; every config/ file's print against the saved
# one (tests/config/effective/).
planepose_test(test_config_docs SOURCES test_config_docs.cpp DEPS planepose::config)
