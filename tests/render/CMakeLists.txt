# The spot renderer (issue 3): geometry against the measurement core, determinism, sensor model,
# distractors, the no-allocation promise, and the render command.
planepose_test(test_render SOURCES test_render.cpp test_distractors.cpp DEPS planepose::render)
target_include_directories(test_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
# Its own binary: it replaces the global operator new to count allocations.
planepose_test(test_render_alloc SOURCES test_render_alloc.cpp DEPS planepose::render)
target_include_directories(test_render_alloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
# Config keys of the render and the `planepose render` command (runs the binary).
planepose_test(test_render_cli SOURCES test_render_cli.cpp
               DEPS planepose::render planepose::imageio planepose::config)
add_dependencies(test_render_cli planepose)
