# One library per concern; dependencies run one way:
# core -> geometry -> rig -> solver -> study (with trajectory); config (YAML I/O) sits beside them for the apps.
function(planepose_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(planepose_${name} ${ARG_SOURCES})
  target_include_directories(planepose_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(planepose_${name} PUBLIC ${ARG_DEPS})
  add_library(planepose::${name} ALIAS planepose_${name})
endfunction()

planepose_library(core SOURCES core/core.cpp DEPS Eigen3::Eigen)
planepose_library(geometry SOURCES geometry/camera.cpp geometry/fit.cpp DEPS planepose::core)
planepose_library(rig SOURCES rig/rig.cpp DEPS planepose::geometry)
planepose_library(solver SOURCES solver/pm.cpp solver/tm.cpp DEPS planepose::rig)
planepose_library(config SOURCES config/config.cpp DEPS planepose::solver yaml-cpp)
planepose_library(trajectory SOURCES trajectory/trajectory.cpp DEPS planepose::core)
planepose_library(study SOURCES study/montecarlo.cpp DEPS planepose::solver planepose::trajectory)
