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

set(PLANEPOSE_LCM_TYPES pose_t spots_t health_t truth_t frame_t record_config_t record_gap_t rig_t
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
# SYSTEM: the generated code is not ours to keep free of -Wextra warnings. Installed, the headers
# and the consumers' helper planepose/client.hpp lie side by side under include/.
target_include_directories(planepose_lcmtypes SYSTEM INTERFACE $<BUILD_INTERFACE:${_cpp_root}>
                                                               $<INSTALL_INTERFACE:include>)
target_link_libraries(planepose_lcmtypes INTERFACE PkgConfig::LCM)
# Followed transitively by every target that links planepose_lcmtypes (CMake >= 3.19), so the
# headers exist before any dependent source compiles.
add_dependencies(planepose_lcmtypes planepose_lcmtypes_cpp)
add_library(planepose::lcmtypes ALIAS planepose_lcmtypes)
set_target_properties(planepose_lcmtypes PROPERTIES EXPORT_NAME cpp)

# ---- Legacy layouts (C++ only, for the recording reader; never installed) ----------------------
# frame_v1_t: frame_t of recordings made before frames carried their time's quality.
set(_legacy_root ${PROJECT_BINARY_DIR}/lcm_gen/legacy)
set(_legacy_header ${_legacy_root}/${PLANEPOSE_LCM_PACKAGE}/frame_v1_t.hpp)
add_custom_command(
  OUTPUT ${_legacy_header}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_legacy_root}
  COMMAND ${LCM_GEN_EXECUTABLE} -x --cpp-std c++11 --cpp-hpath ${_legacy_root}
          ${CMAKE_CURRENT_SOURCE_DIR}/legacy/frame_v1_t.lcm
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/legacy/frame_v1_t.lcm
  COMMENT "lcm-gen: C++ header of the legacy frame_v1_t"
  VERBATIM)
add_custom_target(planepose_lcmtypes_legacy_cpp DEPENDS ${_legacy_header})
add_library(planepose_lcmtypes_legacy INTERFACE)
target_include_directories(planepose_lcmtypes_legacy SYSTEM INTERFACE ${_legacy_root})
target_link_libraries(planepose_lcmtypes_legacy INTERFACE planepose_lcmtypes)
add_dependencies(planepose_lcmtypes_legacy planepose_lcmtypes_legacy_cpp)

# ---- C (for consumers written in C: libplanepose_lcmtypes_c, installed) ------------------------
set(_c_root ${PROJECT_BINARY_DIR}/lcm_gen/c)
set(_c_sources "")
set(_c_headers "")
foreach(_t IN LISTS PLANEPOSE_LCM_TYPES)
  list(APPEND _c_sources ${_c_root}/${PLANEPOSE_LCM_PACKAGE}_${_t}.c)
  list(APPEND _c_headers ${_c_root}/${PLANEPOSE_LCM_PACKAGE}_${_t}.h)
endforeach()
add_custom_command(
  OUTPUT ${_c_sources} ${_c_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_c_root}
  COMMAND ${LCM_GEN_EXECUTABLE} -c --c-cpath ${_c_root} --c-hpath ${_c_root} ${_lcm_files}
  DEPENDS ${_lcm_files}
  COMMENT "lcm-gen: C sources for ${PLANEPOSE_LCM_TYPES}"
  VERBATIM)
add_library(planepose_lcmtypes_c SHARED ${_c_sources})
# The generated code is lcm-gen's: no warnings of ours asked of it.
set_source_files_properties(${_c_sources} PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(planepose_lcmtypes_c PUBLIC $<BUILD_INTERFACE:${_c_root}>
                                                       $<INSTALL_INTERFACE:include>)
target_link_libraries(planepose_lcmtypes_c PUBLIC PkgConfig::LCM)
set_target_properties(planepose_lcmtypes_c PROPERTIES
  EXPORT_NAME c
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET default)
add_library(planepose::lcmtypes_c ALIAS planepose_lcmtypes_c)

# ---- Python (lcm-gen -p: encode/decode with the standard library; the transport needs LCM's own
# Python module, which Debian does not package; docs/consumers.md) -------------------------------
set(_py_root ${PROJECT_BINARY_DIR}/lcm_gen/python)
set(_py_files ${_py_root}/${PLANEPOSE_LCM_PACKAGE}/__init__.py)
foreach(_t IN LISTS PLANEPOSE_LCM_TYPES)
  list(APPEND _py_files ${_py_root}/${PLANEPOSE_LCM_PACKAGE}/${_t}.py)
endforeach()
add_custom_command(
  OUTPUT ${_py_files}
  # lcm-gen adds to an existing __init__.py: start from none.
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_py_root}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_py_root}
  COMMAND ${LCM_GEN_EXECUTABLE} -p --ppath ${_py_root} ${_lcm_files}
  COMMAND ${CMAKE_COMMAND} -DDIR=${_py_root}/${PLANEPOSE_LCM_PACKAGE}
          -P ${PROJECT_SOURCE_DIR}/cmake/lcmgen_python_fix.cmake
  DEPENDS ${_lcm_files} ${PROJECT_SOURCE_DIR}/cmake/lcmgen_python_fix.cmake
  COMMENT "lcm-gen: Python package ${PLANEPOSE_LCM_PACKAGE}"
  VERBATIM)
add_custom_target(planepose_lcmtypes_python ALL DEPENDS ${_py_files})
set_target_properties(planepose_lcmtypes_python PROPERTIES PLANEPOSE_PYTHON_ROOT ${_py_root})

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

# ---- Installation (cmake --install, scripts/package; docs/consumers.md) ------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
# Debian's path for Python packages of every Python 3 (/usr/lib/python3/dist-packages).
set(PLANEPOSE_PYTHON_DIR "lib/python3/dist-packages" CACHE STRING
    "Where the generated Python package `planepose` is installed, relative to the prefix")

install(FILES ${_lcm_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/planepose/lcm_types
        COMPONENT lcmtypes)
install(FILES ${_cpp_headers} ${PROJECT_SOURCE_DIR}/include/planepose/client.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/planepose COMPONENT lcmtypes)
install(FILES ${_c_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT lcmtypes)
install(TARGETS planepose_lcmtypes planepose_lcmtypes_c EXPORT planepose_lcmtypes_targets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT lcmtypes)
install(DIRECTORY ${_py_root}/${PLANEPOSE_LCM_PACKAGE} DESTINATION ${PLANEPOSE_PYTHON_DIR}
        COMPONENT lcmtypes)
if(TARGET planepose_lcmtypes_java)
  install(FILES ${_jar} DESTINATION ${CMAKE_INSTALL_DATADIR}/java COMPONENT lcmtypes)
  set(PLANEPOSE_INSTALLED_JAR "${CMAKE_INSTALL_DATADIR}/java/planepose_lcmtypes.jar")
else()
  set(PLANEPOSE_INSTALLED_JAR "")
endif()

set(_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/planepose_lcmtypes)
install(EXPORT planepose_lcmtypes_targets NAMESPACE planepose_lcmtypes::
        FILE planepose_lcmtypes_targets.cmake DESTINATION ${_cmake_dir} COMPONENT lcmtypes)
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/planepose_lcmtypesConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypesConfig.cmake
  INSTALL_DESTINATION ${_cmake_dir}
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_DATADIR PLANEPOSE_PYTHON_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypesConfigVersion.cmake
                                 COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypesConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/planepose_lcmtypesConfigVersion.cmake
        DESTINATION ${_cmake_dir} COMPONENT lcmtypes)

# pkg-config: relative to its own folder, so that the tree works wherever it is unpacked.
string(REGEX REPLACE "[^/]+" ".." PLANEPOSE_PC_UP "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
configure_file(${PROJECT_SOURCE_DIR}/cmake/planepose-lcmtypes.pc.in
               ${CMAKE_CURRENT_BINARY_DIR}/planepose-lcmtypes.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/planepose-lcmtypes.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT lcmtypes)
