cmake_minimum_required(VERSION 3.22)
project(planepose VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PLANEPOSE_WERROR "Treat warnings as errors" ON)
set(PLANEPOSE_SANITIZE "" CACHE STRING "Sanitizers: '', 'address;undefined' or 'thread'")
option(PLANEPOSE_BUILD_TESTS "Build the test suite" ON)
option(PLANEPOSE_FUZZ "Build the libFuzzer targets (fuzz/; needs clang)" OFF)

add_compile_options(-Wall -Wextra)
# lld where it is installed (scripts/setup installs it): it links the ~60 test binaries, each with
# the static libraries and, in the sanitizer builds, their line tables, in about half GNU ld's time.
option(PLANEPOSE_LLD "Link with lld when the compiler can use it" ON)
if(PLANEPOSE_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld PLANEPOSE_HAVE_LLD)
  if(PLANEPOSE_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()
if(PLANEPOSE_WERROR)
  add_compile_options(-Werror)
endif()
if(PLANEPOSE_SANITIZE)
  string(REPLACE ";" "," _san "${PLANEPOSE_SANITIZE}")
  # -O1: Eigen at -O0 runs the Monte Carlo tests tens of times slower; -O1 keeps stacks exact.
  # -g1: line tables, all a sanitizer report needs for function, file and line; full -g (Eigen,
  # Ceres, OpenCV templates in every test binary) made the two sanitizer builds ~7 GB, and
  # filled a CI machine's disk. PLANEPOSE_SANITIZE_DEBUG=-g for a debugger's locals.
  set(PLANEPOSE_SANITIZE_DEBUG "-g1" CACHE STRING "Debug-info flag of the sanitizer builds")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer -fno-sanitize-recover=all -O1
                      ${PLANEPOSE_SANITIZE_DEBUG})
  add_link_options(-fsanitize=${_san})
  if("undefined" IN_LIST PLANEPOSE_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 miscompiles calls through pointers to member functions under -fsanitize=vptr
    # (this == nullptr), which is how lcm::LCM::subscribe dispatches to a handler object.
    # (The asan preset builds with clang, which checks vptr too.)
    add_compile_options(-fno-sanitize=vptr)
    add_link_options(-fno-sanitize=vptr)
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
# The one JSON writer of every --json output and summary.json, and the tests' JSON reader.
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
# XXH3-64, the checksum of the recordings' events (libxxhash-dev).
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

add_subdirectory(lcm_types)
add_subdirectory(src)
add_subdirectory(apps)
include(cmake/package.cmake)
if(PLANEPOSE_FUZZ)
  add_subdirectory(fuzz)
endif()

if(PLANEPOSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
