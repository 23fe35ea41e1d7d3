planepose_test(test_solver SOURCES test_pm.cpp test_tm.cpp DEPS planepose::solver)
target_include_directories(test_solver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
