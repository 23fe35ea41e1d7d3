# One library per concern; dependencies run one way:
# core -> image -> geometry -> rig -> solver -> study (with trajectory); config (YAML I/O) sits beside them for the apps.
function(planepose_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(planepose_${name} ${ARG_SOURCES})
  target_include_directories(planepose_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(planepose_${name} PUBLIC ${ARG_DEPS})
  add_library(planepose::${name} ALIAS planepose_${name})
endfunction()

planepose_library(core SOURCES core/core.cpp core/options.cpp DEPS Eigen3::Eigen)
# A camera's clock mapped to the host's from latches of its counter (pure; issue 16).
planepose_library(timebase SOURCES timebase/clock_map.cpp DEPS)
planepose_library(image SOURCES image/image.cpp image/detector.cpp DEPS planepose::core)
planepose_library(geometry SOURCES geometry/camera.cpp geometry/fit.cpp DEPS planepose::core)
planepose_library(rig SOURCES rig/rig.cpp DEPS planepose::geometry planepose::image)
find_package(Ceres REQUIRED)
planepose_library(solver SOURCES solver/pm.cpp solver/ml.cpp solver/tm.cpp
                  DEPS planepose::rig Ceres::ceres)
# Beam association and the per-frame tracking loop (detector + assignment + verified pose).
planepose_library(associate SOURCES associate/assignment.cpp associate/associator.cpp
                  associate/reacquire.cpp associate/tracker.cpp associate/motion.cpp
                  DEPS planepose::solver planepose::image)
# The live pipeline: its stages (stages.hpp), their wiring, threads and SPSC rings (pipeline.cpp)
# and the pairing policy (pairer.cpp, pure); the only library with threads besides the simulated
# cameras and the acquisition.
# Angular and linear rates from the poses (issue 17): a pure filter the output stage runs.
planepose_library(rates SOURCES rates/rates.cpp DEPS planepose::core)
find_package(Threads REQUIRED)
planepose_library(pipeline SOURCES pipeline/pipeline.cpp pipeline/pairer.cpp
                  pipeline/detect_stage.cpp pipeline/solve_stage.cpp pipeline/output_stage.cpp
                  DEPS planepose::associate planepose::rates Threads::Threads)
planepose_library(trajectory SOURCES trajectory/trajectory.cpp DEPS planepose::core)
planepose_library(study SOURCES study/montecarlo.cpp study/error_stats.cpp study/sweep.cpp
                  DEPS planepose::solver planepose::trajectory)
planepose_library(render SOURCES render/options.cpp render/renderer.cpp
                  DEPS planepose::rig planepose::trajectory)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
planepose_library(imageio SOURCES imageio/image.cpp imageio/folder.cpp imageio/pose_csv.cpp
                  DEPS planepose::render opencv_core opencv_imgcodecs)
# Calibration (issue 8): walls, camera to wall, zero pose, target; OpenCV for starts, Ceres
# (found above, for the solver) to refine.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
planepose_library(calib SOURCES calib/survey.cpp calib/walls.cpp calib/marks.cpp calib/camera.cpp
                  calib/zero.cpp calib/target.cpp
                  DEPS planepose::rig planepose::imageio opencv_core opencv_imgproc opencv_calib3d
                       Ceres::ceres)
# What the tools write for people: gnuplot figures, the accuracy report, the sweep curves (issue 7).
planepose_library(report SOURCES report/output.cpp report/accuracy.cpp report/sweep_output.cpp
                  DEPS planepose::study planepose::imageio nlohmann_json::nlohmann_json)
# Simulated GigE Vision cameras (planepose sim) and the network-free RenderSource (a pipeline
# FrameSource for tests and bench): threads and sockets, above the pure renderer.
find_package(Threads REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
planepose_library(simcam SOURCES simcam/options.cpp simcam/simulator.cpp simcam/render_source.cpp
                  DEPS planepose::render planepose::pipeline planepose::timebase PkgConfig::ARAVIS
                       Threads::Threads)
# The LCM edge (docs/architecture.md): message conversions, the pose publisher, the listener.
planepose_library(lcmio SOURCES lcmio/convert.cpp lcmio/publisher.cpp lcmio/listener.cpp
                  DEPS planepose::core planepose::rig planepose::study planepose_lcmtypes PkgConfig::LCM
                       PkgConfig::XXHASH Threads::Threads)
# Live acquisition from GigE Vision cameras (issue 5): AravisSource, a FrameSource over Aravis
# with its own stream threads, a silence watchdog and reconnects (pipeline.hpp's interfaces).
planepose_library(acquire SOURCES acquire/aravis_source.cpp
                  DEPS planepose::rig planepose::pipeline planepose::timebase PkgConfig::ARAVIS
                       Threads::Threads)
# Recording and replay (issue 6): LCM event logs of frames and outputs, the replay sources.
planepose_library(record SOURCES record/reader.cpp record/writer.cpp record/replay.cpp
                  DEPS planepose::pipeline planepose::lcmio planepose::imageio planepose::study
                       planepose_lcmtypes PkgConfig::LCM PkgConfig::XXHASH Threads::Threads)
# The reader also decodes frames of recordings made before frame_t carried the time's quality.
target_link_libraries(planepose_record PRIVATE planepose_lcmtypes_legacy)
# The YAML loader: composes every module's options into one Config (config.hpp).
planepose_library(config SOURCES config/config.cpp
                  DEPS planepose::solver planepose::render planepose::associate
                       planepose::pipeline planepose::acquire planepose::lcmio planepose::record
                       yaml-cpp)
