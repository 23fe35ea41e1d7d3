# libFuzzer targets: the recording reader, the image-folder reader, the configuration loader and
# the network's messages as the listener takes them.
# scripts/fuzz --seconds S builds and runs them all. libFuzzer needs clang: a build of its own, e.g.
#   cmake -S . -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
#         -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPLANEPOSE_FUZZ=ON -DPLANEPOSE_BUILD_TESTS=OFF \
#         -DPLANEPOSE_WERROR=OFF
#   ninja -C build/fuzz fuzz_recording_reader fuzz_image_folder fuzz_config fuzz_lcm_messages
# The code under test is compiled into each target with the fuzzer's instrumentation and
# AddressSanitizer; the libraries below it are linked as they are.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PLANEPOSE_FUZZ=ON needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)

add_executable(fuzz_recording_reader fuzz_recording_reader.cpp
                                     ${PROJECT_SOURCE_DIR}/src/record/reader.cpp)
target_include_directories(fuzz_recording_reader PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(fuzz_recording_reader PRIVATE planepose_lcmtypes PkgConfig::XXHASH
                                                    Eigen3::Eigen)

find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
add_executable(fuzz_image_folder fuzz_image_folder.cpp ${PROJECT_SOURCE_DIR}/src/imageio/folder.cpp
                                 ${PROJECT_SOURCE_DIR}/src/imageio/image.cpp)
target_include_directories(fuzz_image_folder PRIVATE ${PROJECT_SOURCE_DIR}/include
                                                     ${PROJECT_SOURCE_DIR}/src/imageio)
target_link_libraries(fuzz_image_folder PRIVATE planepose::image opencv_core opencv_imgcodecs
                                                opencv_imgproc)

# The loader with the libraries whose options it checks (linked uninstrumented).
add_executable(fuzz_config fuzz_config.cpp ${PROJECT_SOURCE_DIR}/src/config/config.cpp)
target_link_libraries(fuzz_config PRIVATE planepose::solver planepose::render planepose::associate
                                          planepose::pipeline planepose::acquire planepose::lcmio
                                          planepose::record yaml-cpp)

# The listener's statistics and the message conversions, instrumented, over LCM's own decoders.
add_executable(fuzz_lcm_messages fuzz_lcm_messages.cpp ${PROJECT_SOURCE_DIR}/src/lcmio/listener.cpp
                                 ${PROJECT_SOURCE_DIR}/src/lcmio/convert.cpp
                                 ${PROJECT_SOURCE_DIR}/src/lcmio/publisher.cpp)
target_include_directories(fuzz_lcm_messages PRIVATE ${PROJECT_SOURCE_DIR}/include
                                                     ${PROJECT_SOURCE_DIR}/src/lcmio)
target_link_libraries(fuzz_lcm_messages PRIVATE planepose::core planepose::rig planepose::study
                                                planepose_lcmtypes PkgConfig::LCM PkgConfig::XXHASH)

foreach(_t fuzz_recording_reader fuzz_image_folder fuzz_config fuzz_lcm_messages)
  target_compile_options(${_t} PRIVATE ${_fuzz_flags})
  target_link_options(${_t} PRIVATE ${_fuzz_flags})
endforeach()
