planepose_test(test_timebase SOURCES test_clock_map.cpp DEPS planepose::timebase)
