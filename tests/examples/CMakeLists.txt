# The package and its example consumers (issue 17): the Debian package of this build
# (package_check.cmake), the three examples built against it (build_examples.cmake), the Python
# types decoding C++ bytes (decode_python.py), and the C++, C and Java clients run against the
# simulated rig (test_examples_live.cpp).
#
# The Release build only: the package is made from it (scripts/package); the sanitized builds
# would package sanitized binaries, and their rig runs at 20 Hz, not the clients' 50 Hz.
if(PLANEPOSE_SANITIZE)
  return()
endif()

set(_out ${CMAKE_BINARY_DIR}/test-tmp/package)
add_test(NAME package_deb
         COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DOUT=${_out}
                 -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/package_check.cmake)
set_tests_properties(package_deb PROPERTIES FIXTURES_SETUP package_root TIMEOUT 300
                                            LABELS package)

add_test(NAME package_examples_build
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/examples -DROOT=${_out}/root
                 -DOUT=${_out}/examples -P ${CMAKE_CURRENT_SOURCE_DIR}/build_examples.cmake)
set_tests_properties(package_examples_build PROPERTIES FIXTURES_REQUIRED package_root
                                                       FIXTURES_SETUP examples_built TIMEOUT 300
                                                       LABELS package)

# The generated Python package decodes the C++ samples (tests/lcm, built with the jar).
if(TARGET lcm_types_write_samples)
  get_target_property(_types planepose_lcmtypes_java PLANEPOSE_LCM_TYPES)
  find_program(PLANEPOSE_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT PLANEPOSE_SYSTEM_PYTHON3)
    message(FATAL_ERROR "/usr/bin/python3 not found (Debian's python3)")
  endif()
  add_test(NAME package_python_decodes_cpp
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${_out}/root/usr/lib/python3/dist-packages
                   ${PLANEPOSE_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/decode_python.py
                   ${CMAKE_BINARY_DIR}/tests/lcm/samples ${_types})
  set_tests_properties(package_python_decodes_cpp PROPERTIES
                       FIXTURES_REQUIRED "package_root;lcm_samples" LABELS package
                       PASS_REGULAR_EXPRESSION "decode_python: all [0-9]+ types decode")
endif()

set(_defs PLANEPOSE_EXAMPLES_BUILD="${_out}/examples" PLANEPOSE_PACKAGE_ROOT="${_out}/root")
if(TARGET planepose_lcmtypes_java)
  list(APPEND _defs PLANEPOSE_JAVA="${PLANEPOSE_JAVA}" PLANEPOSE_LCM_JAR="${PLANEPOSE_LCM_JAR}")
endif()
planepose_live_test(test_examples_live SOURCES test_examples_live.cpp
                    DEPS planepose::trajectory planepose::config
                    DEFINITIONS ${_defs} FIXTURES_REQUIRED examples_built)
