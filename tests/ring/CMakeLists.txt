# The SPSC ring of the pipeline and the recorder (include/planepose/ring.hpp): header only, so the
# test needs the include folder and nothing else of planepose.
planepose_test(test_ring SOURCES test_ring.cpp LABELS threaded)
target_include_directories(test_ring PRIVATE ${PROJECT_SOURCE_DIR}/include)
