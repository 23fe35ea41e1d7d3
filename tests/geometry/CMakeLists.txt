planepose_test(test_geometry SOURCES test_camera.cpp test_fit.cpp DEPS planepose::geometry)
