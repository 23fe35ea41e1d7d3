# LCM message types of package `planepose` (docs/lcm.md).
#
# LCM 1.3.1 ships no CMake support, so the bindings are generated here with lcm-gen:
#   - C++ headers into ${PROJECT_BINARY_DIR}/lcm_gen/cpp/planepose/<type>.hpp, exposed by the
#     INTERFACE library `planepose_lcmtypes` (#include "planepose/pose_t.hpp");
#   - when a JDK and lcm.jar are present, Java classes packed into
#     ${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypes.jar, so that lcm-spy decodes every channel.

find_program(LCM_GEN_EXECUTABLE lcm-gen
             DOC "lcm-gen from liblcm-bin, generates the LCM type bindings")
if(NOT LCM_GEN_EXECUTABLE)
  message(FATAL_ERROR "lcm-gen not found: install the Debian package liblcm-bin (scripts/setup does)")
endif()
if(NOT TARGET PkgConfig::LCM)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
endif()

set(PLANEPOSE_LCM_TYPES pose_t spots_t health_t truth_t frame_t record_config_t record_gap_t
                        record_format_t)
set(PLANEPOSE_LCM_PACKAGE planepose)

set(_lcm_files "")
foreach(_t IN LISTS PLANEPOSE_LCM_TYPES)
  list(APPEND _lcm_files ${CMAKE_CURRENT_SOURCE_DIR}/${_t}.lcm)
endforeach()

# ---- C++ ---------------------------------------------------------------------------------------
set(_cpp_root ${PROJECT_BINARY_DIR}/lcm_gen/cpp)
set(_cpp_headers "")
foreach(_t IN LISTS PLANEPOSE_LCM_TYPES)
  list(APPEND _cpp_headers ${_cpp_root}/${PLANEPOSE_LCM_PACKAGE}/${_t}.hpp)
endforeach()

add_custom_command(
  OUTPUT ${_cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_cpp_root}
  COMMAND ${LCM_GEN_EXECUTABLE} -x --cpp-std c++11 --cpp-hpath ${_cpp_root} ${_lcm_files}
  DEPENDS ${_lcm_files}
  COMMENT "lcm-gen: C++ headers for ${PLANEPOSE_LCM_TYPES}"
  VERBATIM)
add_custom_target(planepose_lcmtypes_cpp DEPENDS ${_cpp_headers})

# The headers as sources give the INTERFACE library a build target of its own
# (`cmake --build . --target planepose_lcmtypes` generates them).
add_library(planepose_lcmtypes INTERFACE ${_cpp_headers})
# SYSTEM: the generated code is not ours to keep free of -Wextra warnings.
target_include_directories(planepose_lcmtypes SYSTEM INTERFACE ${_cpp_root})
target_link_libraries(planepose_lcmtypes INTERFACE PkgConfig::LCM)
# Followed transitively by every target that links planepose_lcmtypes (CMake >= 3.19), so the
# headers exist before any dependent source compiles.
add_dependencies(planepose_lcmtypes planepose_lcmtypes_cpp)
add_library(planepose::lcmtypes ALIAS planepose_lcmtypes)

# ---- Java (for lcm-spy) ------------------------------------------------------------------------
option(PLANEPOSE_LCM_JAVA "Build planepose_lcmtypes.jar for lcm-spy when a JDK is present" ON)

if(PLANEPOSE_LCM_JAVA)
  find_program(PLANEPOSE_JAVAC javac)
  find_program(PLANEPOSE_JAR_TOOL jar)
  find_program(PLANEPOSE_JAVA java)
  find_file(PLANEPOSE_LCM_JAR lcm.jar PATHS /usr/share/java /usr/local/share/java NO_DEFAULT_PATH)
  # Only lcm-spy's charts need it (libjchart2d-java); the types build without it.
  find_file(PLANEPOSE_JCHART2D_JAR jchart2d.jar PATHS /usr/share/java /usr/local/share/java
            NO_DEFAULT_PATH)

  set(_java_missing "")
  foreach(_pair "PLANEPOSE_JAVAC=javac" "PLANEPOSE_JAR_TOOL=jar" "PLANEPOSE_JAVA=java"
                "PLANEPOSE_LCM_JAR=lcm.jar")
    string(REPLACE "=" ";" _pair "${_pair}")
    list(GET _pair 0 _v)
    list(GET _pair 1 _name)
    if(NOT ${_v})
      list(APPEND _java_missing ${_name})
    endif()
  endforeach()

  if(_java_missing)
    list(JOIN _java_missing ", " _java_missing)
    message(STATUS "planepose: planepose_lcmtypes.jar not built (not found: ${_java_missing}); "
                   "install default-jdk-headless and liblcm-java for lcm-spy support")
  else()
    set(_java_root ${PROJECT_BINARY_DIR}/lcm_gen/java)
    set(_java_classes ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
    set(_jar ${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypes.jar)
    set(_java_sources "")
    foreach(_t IN LISTS PLANEPOSE_LCM_TYPES)
      list(APPEND _java_sources ${_java_root}/${PLANEPOSE_LCM_PACKAGE}/${_t}.java)
    endforeach()

    add_custom_command(
      OUTPUT ${_java_sources}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${_java_root}
      COMMAND ${LCM_GEN_EXECUTABLE} -j --jpath ${_java_root} ${_lcm_files}
      DEPENDS ${_lcm_files}
      COMMENT "lcm-gen: Java sources for ${PLANEPOSE_LCM_TYPES}"
      VERBATIM)
    add_custom_command(
      OUTPUT ${_jar}
      COMMAND ${CMAKE_COMMAND} -E rm -rf ${_java_classes}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${_java_classes}
      COMMAND ${PLANEPOSE_JAVAC} -nowarn -encoding UTF-8 -cp ${PLANEPOSE_LCM_JAR}
              -d ${_java_classes} ${_java_sources}
      COMMAND ${PLANEPOSE_JAR_TOOL} cf ${_jar} -C ${_java_classes} .
      DEPENDS ${_java_sources}
      COMMENT "javac + jar: planepose_lcmtypes.jar"
      VERBATIM)
    add_custom_target(planepose_lcmtypes_java ALL DEPENDS ${_jar})
    set_target_properties(planepose_lcmtypes_java PROPERTIES
      PLANEPOSE_JAR_FILE ${_jar}
      PLANEPOSE_LCM_TYPES "${PLANEPOSE_LCM_TYPES}")
    message(STATUS "planepose: building ${_jar} for lcm-spy")
  endif()
endif()
