add_executable(planepose
  planepose/main.cpp
  planepose/cli.cpp
  planepose/bench_live.cpp
  planepose/cmd_bench.cpp
  planepose/bench_replay.cpp
  planepose/cmd_design.cpp
  planepose/cmd_calibrate.cpp
  planepose/cmd_listen.cpp
  planepose/cmd_montecarlo.cpp
  planepose/cmd_render.cpp
  planepose/cmd_report.cpp
  planepose/montecarlo_sweep.cpp
  planepose/cmd_run.cpp
  planepose/cmd_export.cpp
  planepose/cmd_sim.cpp
  planepose/cmd_spots.cpp
  planepose/daemon.cpp
  planepose/version.cpp)
# The version and the commit this binary is built from (planepose --version, the daemon's first
# log line): version.hpp is written anew at every build, and only when the commit changed is
# version.cpp recompiled.
set(_version_h ${CMAKE_CURRENT_BINARY_DIR}/generated/planepose_build_version.h)
add_custom_target(planepose_build_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${_version_h}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${_version_h}
  COMMENT "planepose version from git describe")
add_dependencies(planepose planepose_build_version)
target_include_directories(planepose PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# main.cpp dispatches; commands.hpp lists the subcommands.
find_package(benchmark REQUIRED)
target_include_directories(planepose PRIVATE planepose)
# opencv_imgproc: the OpenCV baseline of bench's detect_full_frame_ms (threshold, connected
# components, moments); the library itself finds OpenCV (src/CMakeLists.txt).
target_link_libraries(planepose PRIVATE planepose::config planepose::study planepose::trajectory
                                        planepose::render planepose::imageio planepose::simcam
                                        planepose::image planepose::associate
                                        planepose::pipeline planepose::acquire planepose::lcmio
                                        planepose::record
                                        planepose_lcmtypes benchmark::benchmark opencv_imgproc
                                        planepose::calib
                                        planepose::report nlohmann_json::nlohmann_json)
