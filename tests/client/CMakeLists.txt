# The consumers' helper (include/planepose/client.hpp, issue 17), compiled as C++17: the header
# promises C++17 and nothing beyond the generated types.
planepose_test(test_client SOURCES test_client.cpp DEPS planepose_lcmtypes)
set_target_properties(test_client PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(test_client PRIVATE ${PROJECT_SOURCE_DIR}/include)
