# The spot detector (issue 4): centroids against the Cramér-Rao bound, gates, tracking mode.
planepose_test(test_detector SOURCES test_detector.cpp DEPS planepose::image)
planepose_test(test_detector_gates SOURCES test_detector_gates.cpp DEPS planepose::image)
planepose_test(test_detector_render SOURCES test_detector_render.cpp
               DEPS planepose::image planepose::render planepose::config planepose::trajectory)
# Its own binary: it replaces the global operator new to count allocations.
planepose_test(test_detector_alloc SOURCES test_detector_alloc.cpp DEPS planepose::image)
