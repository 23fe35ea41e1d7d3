add_executable(planepose
  planepose/main.cpp
  planepose/cli.cpp
  planepose/cmd_bench.cpp
  planepose/cmd_montecarlo.cpp
  planepose/cmd_render.cpp
  planepose/cmd_run.cpp
  planepose/cmd_sim.cpp)
# main.cpp dispatches; commands.hpp lists the subcommands.
find_package(benchmark REQUIRED)
target_include_directories(planepose PRIVATE planepose)
target_link_libraries(planepose PRIVATE planepose::config planepose::study planepose::trajectory
                                        planepose::render planepose::imageio planepose::simcam
                                        planepose_lcmtypes benchmark::benchmark)
install(TARGETS planepose RUNTIME DESTINATION bin)
