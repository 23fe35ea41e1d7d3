# Run after `lcm-gen -p` (lcm_types/CMakeLists.txt): LCM 1.3.1's Python output decodes a boolean
# array as `map(bool, ...)`, a one-pass iterator in Python 3 (a list in Python 2, which it was
# written for), so that `msg.connected[0]` and re-encoding a decoded message fail. Makes it a
# list. Usage: cmake -DDIR=<package folder> -P lcmgen_python_fix.cmake
file(GLOB files "${DIR}/*.py")
foreach(f IN LISTS files)
  file(READ "${f}" text)
  string(REGEX REPLACE "= map\\(bool, ([^\n]*)\\)\n" "= list(map(bool, \\1))\n" fixed "${text}")
  if(NOT fixed STREQUAL text)
    file(WRITE "${f}" "${fixed}")
  endif()
endforeach()
