planepose_test(test_trajectory SOURCES test_trajectory.cpp DEPS planepose::trajectory)
