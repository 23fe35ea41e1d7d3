planepose_test(test_rig SOURCES test_rig.cpp DEPS planepose::rig)
target_include_directories(test_rig PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
