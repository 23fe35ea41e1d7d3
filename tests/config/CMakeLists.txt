planepose_test(test_config SOURCES test_config.cpp DEPS planepose::config)
