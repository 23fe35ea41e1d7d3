planepose_test(test_study SOURCES test_montecarlo.cpp test_ml_study.cpp test_design.cpp DEPS planepose::study planepose::config)
target_include_directories(test_study PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
