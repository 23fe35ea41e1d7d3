# A minimal sun-sensor stimulator client, built against the installed planepose package:
#   cmake -S . -B build [-DCMAKE_PREFIX_PATH=/where/planepose/is/installed] && cmake --build build
cmake_minimum_required(VERSION 3.16)
project(planepose_sun_sensor_client LANGUAGES CXX)

find_package(planepose_lcmtypes 0.1 REQUIRED)
find_package(Threads REQUIRED)

add_executable(sun_sensor_client sun_sensor_client.cpp)
# The client helper is C++17; the generated types need C++11.
target_compile_features(sun_sensor_client PRIVATE cxx_std_17)
target_link_libraries(sun_sensor_client PRIVATE planepose_lcmtypes::cpp Threads::Threads)
