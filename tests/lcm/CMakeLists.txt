# Tests of the generated LCM types (lcm_types/).
planepose_test(test_lcm_types SOURCES test_lcm_types.cpp DEPS planepose_lcmtypes PkgConfig::LCM)

# The Java side, only where planepose_lcmtypes.jar is built (lcm_types/CMakeLists.txt).
if(TARGET planepose_lcmtypes_java)
  get_target_property(_jar planepose_lcmtypes_java PLANEPOSE_JAR_FILE)
  get_target_property(_types planepose_lcmtypes_java PLANEPOSE_LCM_TYPES)
  string(REPLACE ";" "," _types_csv "${_types}")

  # 1. The jar holds a class per type.
  add_test(NAME lcm_types_jar_lists_classes
           COMMAND ${CMAKE_COMMAND} -DJAR_TOOL=${PLANEPOSE_JAR_TOOL} -DJAR=${_jar}
                   -DTYPES=${_types_csv} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_jar.cmake)

  # 2. The Java classes decode what the C++ side encodes, found by fingerprint as lcm-spy does.
  add_executable(lcm_types_write_samples write_samples.cpp)
  target_link_libraries(lcm_types_write_samples PRIVATE planepose_lcmtypes)

  set(_check_dir ${CMAKE_CURRENT_BINARY_DIR}/decode_check)
  # javac of one test class into _check_dir, against LCM's jar and ours.
  function(planepose_test_java_class name what)
    add_custom_command(
      OUTPUT ${_check_dir}/${name}.class
      COMMAND ${CMAKE_COMMAND} -E make_directory ${_check_dir}
      COMMAND ${PLANEPOSE_JAVAC} -nowarn -encoding UTF-8 -cp ${PLANEPOSE_LCM_JAR}:${_jar}
              -d ${_check_dir} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.java
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.java ${_jar} planepose_lcmtypes_java
      COMMENT "javac: ${name} (${what})"
      VERBATIM)
  endfunction()
  planepose_test_java_class(DecodeCheck "lcm-spy stand-in")
  planepose_test_java_class(SpyCheck "lcm-spy's window, asked what it decoded")
  add_custom_target(lcm_types_decode_check ALL DEPENDS ${_check_dir}/DecodeCheck.class
                                                       ${_check_dir}/SpyCheck.class)

  # The class path of the lcm-spy command in README.md (jchart2d only where installed).
  set(_spy_cp ${PLANEPOSE_LCM_JAR})
  if(PLANEPOSE_JCHART2D_JAR)
    string(APPEND _spy_cp ":${PLANEPOSE_JCHART2D_JAR}")
  endif()
  string(APPEND _spy_cp ":${_jar}:${_check_dir}")
  # Also for lcm-spy's own test (tests/lcmio/test_lcm_spy_live.cpp).
  set(PLANEPOSE_TEST_SPY_CLASSPATH ${_spy_cp} PARENT_SCOPE)

  set(_samples ${CMAKE_CURRENT_BINARY_DIR}/samples)
  add_test(NAME lcm_types_samples_encode COMMAND lcm_types_write_samples ${_samples})
  add_test(NAME lcm_types_java_decodes_cpp
           COMMAND ${PLANEPOSE_JAVA} -cp ${_spy_cp}
                   DecodeCheck ${_samples} ${_types})
  set_tests_properties(lcm_types_samples_encode PROPERTIES FIXTURES_SETUP lcm_samples)
  set_tests_properties(lcm_types_java_decodes_cpp PROPERTIES FIXTURES_REQUIRED lcm_samples
                                                             TIMEOUT 120)
endif()
