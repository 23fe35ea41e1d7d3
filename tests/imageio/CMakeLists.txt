# Image files (PNG / TIFF, 8 / 16 bit) and image folders (frames.csv, truth.csv).
planepose_test(test_imageio SOURCES test_imageio.cpp test_pose_csv.cpp DEPS planepose::imageio)
target_include_directories(test_imageio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
