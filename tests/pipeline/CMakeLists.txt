# The live pipeline (issue 5) on rendered frames through simcam's RenderSource.
planepose_test(test_pipeline SOURCES test_pipeline.cpp
               DEPS planepose::pipeline planepose::simcam planepose::config planepose::trajectory
               LABELS threaded)
# Issue 7 end to end: the ML solver on rendered paper-5.2 frames against the Cramer-Rao bound.
# PipelineMlPaper's tests share one rendered run (one process).
planepose_test(test_pipeline_ml SOURCES test_pipeline_ml.cpp
               DEPS planepose::pipeline planepose::simcam planepose::config planepose::study
                    planepose_lcmtypes
               ONE_PROCESS_SUITES PipelineMlPaper)
# The pairing policy (pairer.hpp) without threads: every branch of the solve stage's decisions.
planepose_test(test_pairer SOURCES test_pairer.cpp DEPS planepose::pipeline)
# The stages (src/pipeline/stages.hpp, internal) one at a time on the test's thread.
planepose_test(test_stages SOURCES test_stages.cpp
               DEPS planepose::pipeline planepose::render planepose::config)
target_include_directories(test_stages PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline)
