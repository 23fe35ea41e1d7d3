# Calibration (issue 8) on synthetic truth: walls, marks in rendered images, camera to wall and
# intrinsics, the zero pose, and the bad inputs each tool must refuse.
planepose_test(test_calib SOURCES test_walls.cpp test_camera.cpp test_zero.cpp test_target.cpp
               test_end_to_end.cpp
               DEPS planepose::calib planepose::config planepose::render planepose::imageio)
# The command line: runs the planepose binary on generated inputs.
planepose_test(test_calibrate_cli SOURCES test_calibrate_cli.cpp
               DEPS planepose::calib planepose::config planepose::render planepose::imageio)
add_dependencies(test_calibrate_cli planepose)
