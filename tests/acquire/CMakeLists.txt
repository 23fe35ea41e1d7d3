# AravisSource (issue 5): its option checks (pure), then the live tests against the simulated
# cameras (planepose::simcam) over real GigE Vision inside a private network namespace.
planepose_test(test_acquire_options SOURCES test_acquire_options.cpp DEPS planepose::acquire)

planepose_live_test(test_acquire_live SOURCES test_acquire_live.cpp
                    DEPS planepose::acquire planepose::simcam planepose::config)
