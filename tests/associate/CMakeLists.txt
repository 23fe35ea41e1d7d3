# Association tests (issue 4): the gated assignment, tracking and re-acquisition on synthetic
# detections, and the no-allocation promise of tracking (its own binary: it counts allocations).
planepose_test(test_associate SOURCES test_assignment.cpp test_track.cpp test_reacquire.cpp
               DEPS planepose::associate planepose::render planepose::config planepose::trajectory)
target_include_directories(test_associate PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
planepose_test(test_associate_alloc SOURCES test_associate_alloc.cpp
               DEPS planepose::associate planepose::render planepose::config planepose::trajectory)
target_include_directories(test_associate_alloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
# The per-frame loop on rendered frames through the spot detector: the acceptance run (10 x 1000
# frame pairs of the paper-5.2 motion with distractors; 1 x 300 in sanitized builds) and
# re-acquisition after a mid-motion start, a missing camera, an occlusion and a reset.
planepose_test(test_tracker SOURCES test_tracker.cpp
               DEPS planepose::associate planepose::render planepose::config planepose::trajectory)
target_include_directories(test_tracker PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
