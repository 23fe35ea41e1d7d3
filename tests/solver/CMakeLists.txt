planepose_test(test_solver SOURCES test_pm.cpp test_ml.cpp test_tm.cpp DEPS planepose::solver)
target_include_directories(test_solver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
# Its own binary: count_allocations.hpp replaces the global allocation functions.
planepose_test(test_ml_allocations SOURCES test_ml_allocations.cpp DEPS planepose::solver)
