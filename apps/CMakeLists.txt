add_executable(planepose
  planepose/main.cpp
  planepose/cli.cpp
  planepose/cmd_montecarlo.cpp
  planepose/cmd_run.cpp)
# main.cpp dispatches; commands.hpp lists the subcommands.
target_include_directories(planepose PRIVATE planepose)
target_link_libraries(planepose PRIVATE planepose::config planepose::study planepose::trajectory
                                        planepose_lcmtypes)
install(TARGETS planepose RUNTIME DESTINATION bin)
