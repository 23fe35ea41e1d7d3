# The accuracy report (planepose report), the gnuplot helper and the error-study sweep.
planepose_test(test_report SOURCES test_report.cpp test_sweep.cpp
               DEPS planepose::report planepose::config opencv_imgcodecs)
target_include_directories(test_report PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_dependencies(test_report planepose)
planepose_cli_test(app_help_report MATCH "planepose report --poses CSV --truth CSV --out DIR"
                   COMMAND $<TARGET_FILE:planepose> report --help)
