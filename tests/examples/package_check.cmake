cmake_minimum_required(VERSION 3.22)
# ctest helper (tests/examples): makes the Debian package of the build tree BUILD as
# scripts/package does (cpack -G DEB), into OUT/deb, checks what it declares and holds, and
# unpacks it into OUT/root (dpkg-deb -x: the files of `dpkg -i`, without touching this machine's
# package database), where the example builds find it.
#   cmake -DBUILD=... -DOUT=... -DVERSION=... -P package_check.cmake
foreach(_v BUILD OUT VERSION)
  if(NOT DEFINED ${_v})
    message(FATAL_ERROR "package_check.cmake: -D${_v}=... missing")
  endif()
endforeach()

include("${CMAKE_CURRENT_LIST_DIR}/run_checked.cmake")

file(REMOVE_RECURSE "${OUT}")
file(MAKE_DIRECTORY "${OUT}/deb")
run(cpack -G DEB --config "${BUILD}/CPackConfig.cmake" -B "${OUT}/deb")
file(GLOB debs "${OUT}/deb/planepose_*.deb")
list(LENGTH debs n)
if(NOT n EQUAL 1)
  message(FATAL_ERROR "expected one planepose_*.deb in ${OUT}/deb, found: ${debs}")
endif()
set(deb "${debs}")
message(STATUS "package: ${deb}")

# The control fields.
run(dpkg-deb --field "${deb}" Package Version Depends Recommends)
set(fields "${out}")
foreach(want "Package: planepose" "Version: ${VERSION}" "Recommends: liblcm-dev")
  string(FIND "${fields}" "${want}" at)
  if(at LESS 0)
    message(FATAL_ERROR "${deb}: no '${want}' in its control fields:\n${fields}")
  endif()
endforeach()
# Every run-time library the binaries link is declared (dpkg-shlibdeps), and each declared
# dependency is one this machine has installed (any one of a set of alternatives).
foreach(lib liblcm1 libaravis-0.8-0 libyaml-cpp libopencv-core libstdc++6)
  string(FIND "${fields}" "${lib}" at)
  if(at LESS 0)
    message(FATAL_ERROR "${deb}: Depends does not name ${lib}:\n${fields}")
  endif()
endforeach()
string(REGEX MATCH "Depends: ([^\n]*)" _ "${fields}")
string(REPLACE ", " ";" depends "${CMAKE_MATCH_1}")
foreach(dep IN LISTS depends)
  string(REPLACE "|" ";" alternatives "${dep}")
  set(met FALSE)
  foreach(alt IN LISTS alternatives)
    string(STRIP "${alt}" alt)
    string(REGEX REPLACE " *\\(.*" "" alt "${alt}")
    execute_process(COMMAND dpkg-query -W -f=\${Status} "${alt}" OUTPUT_VARIABLE status
                    ERROR_QUIET)
    if(status STREQUAL "install ok installed")
      set(met TRUE)
    endif()
  endforeach()
  if(NOT met)
    message(FATAL_ERROR "${deb} depends on '${dep}', of which nothing is installed here")
  endif()
endforeach()
run(dpkg-deb --info "${deb}")
foreach(script postinst postrm triggers shlibs)
  string(FIND "${out}" " ${script} " at)
  if(at LESS 0)
    message(FATAL_ERROR "${deb}: no ${script} in its control archive:\n${out}")
  endif()
endforeach()

# The files: unpacked, and the ones a consumer or an operator needs are there.
run(dpkg-deb -x "${deb}" "${OUT}/root")
set(want
    usr/bin/planepose
    usr/lib/systemd/system/planepose.service
    usr/lib/sysusers.d/planepose.conf
    usr/share/planepose/config/paper-rig.yaml
    usr/share/planepose/lcm_types/pose_t.lcm
    usr/include/planepose/pose_t.hpp
    usr/include/planepose/client.hpp
    usr/include/planepose_pose_t.h
    usr/lib/libplanepose_lcmtypes_c.so
    usr/lib/libplanepose_lcmtypes_c.so.0
    usr/lib/pkgconfig/planepose-lcmtypes.pc
    usr/lib/cmake/planepose_lcmtypes/planepose_lcmtypesConfig.cmake
    usr/lib/cmake/planepose_lcmtypes/planepose_lcmtypesConfigVersion.cmake
    usr/lib/python3/dist-packages/planepose/__init__.py
    usr/lib/python3/dist-packages/planepose/pose_t.py
    usr/share/java/planepose_lcmtypes.jar
    usr/share/doc/planepose/README.md
    usr/share/doc/planepose/docs/consumers.md
    usr/share/doc/planepose/examples/cpp/sun_sensor_client.cpp)
foreach(f IN LISTS want)
  if(NOT EXISTS "${OUT}/root/${f}")
    message(FATAL_ERROR "${deb} lacks /${f}")
  endif()
endforeach()
# The unit starts the binary where the package puts it.
file(READ "${OUT}/root/usr/lib/systemd/system/planepose.service" unit)
string(FIND "${unit}" "ExecStart=/usr/bin/planepose run" at)
if(at LESS 0)
  message(FATAL_ERROR "the packaged unit does not start /usr/bin/planepose:\n${unit}")
endif()
# The packaged binary runs and names its version.
run("${OUT}/root/usr/bin/planepose" --version)
string(FIND "${out}" "planepose ${VERSION}" at)
if(at LESS 0)
  message(FATAL_ERROR "the packaged binary says '${out}', not 'planepose ${VERSION} ...'")
endif()
message(STATUS "${deb}: control fields, scripts and files as expected; unpacked in ${OUT}/root")
