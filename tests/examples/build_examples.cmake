cmake_minimum_required(VERSION 3.22)
# ctest helper (tests/examples): builds the three examples (examples/) against the package
# unpacked in ROOT (package_check.cmake), as standalone projects in OUT: C++ with CMake and
# find_package(planepose_lcmtypes), C with make and pkg-config, Java with make and the jar.
# Nothing of the build tree is on their paths; the packaged files are the only planepose ones.
#   cmake -DSRC=examples -DROOT=... -DOUT=... -P build_examples.cmake
foreach(_v SRC ROOT OUT)
  if(NOT DEFINED ${_v})
    message(FATAL_ERROR "build_examples.cmake: -D${_v}=... missing")
  endif()
endforeach()

include("${CMAKE_CURRENT_LIST_DIR}/run_checked.cmake")

set(prefix "${ROOT}/usr")
file(REMOVE_RECURSE "${OUT}")
file(COPY "${SRC}/c" "${SRC}/java" DESTINATION "${OUT}")

# C++: the package's CMake config, found under the unpacked root only.
run(${CMAKE_COMMAND} -S "${SRC}/cpp" -B "${OUT}/cpp" -G Ninja -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
file(READ "${OUT}/cpp/CMakeCache.txt" cache)
string(REGEX MATCH "planepose_lcmtypes_DIR:PATH=([^\n]*)" _ "${cache}")
if(NOT CMAKE_MATCH_1 STREQUAL "${prefix}/lib/cmake/planepose_lcmtypes")
  message(FATAL_ERROR "the C++ example found planepose_lcmtypes at '${CMAKE_MATCH_1}', not in ${prefix}")
endif()
run(${CMAKE_COMMAND} --build "${OUT}/cpp")

# C: pkg-config's file from the unpacked root (its paths are relative to its own folder).
set(ENV{PKG_CONFIG_PATH} "${prefix}/lib/pkgconfig")
run(pkg-config --cflags planepose-lcmtypes)
string(FIND "${out}" "${prefix}/lib/pkgconfig/../../include" at)
if(at LESS 0)
  message(FATAL_ERROR "pkg-config planepose-lcmtypes gives '${out}', not the unpacked root's include/")
endif()
run(make -C "${OUT}/c")
run(make -C "${OUT}/java" PREFIX=${prefix})

foreach(f cpp/sun_sensor_client c/pose_printer java/PosePrinter.class)
  if(NOT EXISTS "${OUT}/${f}")
    message(FATAL_ERROR "the example build made no ${OUT}/${f}")
  endif()
endforeach()
message(STATUS "examples built against ${prefix}: C++, C, Java")
