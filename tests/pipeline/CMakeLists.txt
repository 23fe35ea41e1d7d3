# The live pipeline (issue 5) on rendered frames through a test frame source.
planepose_test(test_pipeline SOURCES test_pipeline.cpp
               DEPS planepose::pipeline planepose::render planepose::config planepose::trajectory)
