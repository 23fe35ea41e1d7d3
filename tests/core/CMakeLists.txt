planepose_test(test_core SOURCES test_core.cpp DEPS planepose::core)
