cmake_minimum_required(VERSION 3.25)
# C as well as C++: idlc generates C99 sources for the bus types.
project(deflash VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(DeflashBuild)

find_package(CycloneDDS REQUIRED)
find_package(draco REQUIRED)
find_package(GTest REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
# nanoflann is header-only; Debian's 1.4.3 ships no CMake config.
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)

enable_testing()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
# The command-line programs (deflash, deflashctl, the recorder, generators, benchmarks). The sanitizer build
# of tools/test.sh leaves them out: the tests that run programs as processes (the cell, the recorder, the
# command lines) are slow multi-process tests and run once, in the Release build; every library test runs
# in both (a test executable that needs a program is defined only `if(TARGET <program>)`).
option(DEFLASH_TOOLS "Build the programs under tools/" ON)
if(DEFLASH_TOOLS)
  add_subdirectory(tools)
endif()
add_subdirectory(tests)
