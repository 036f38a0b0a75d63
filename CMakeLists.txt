cmake_minimum_required(VERSION 3.22)
project(rallies VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Event-camera ball-state estimation for robotic table tennis")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(RALLIES_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RALLIES_BUILD_BENCH "Build the Google Benchmark programs" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(OpenCVParts REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Threads REQUIRED)
# Event files in HDF5 (C API, used inside rallies_io only). FindHDF5 probes with a C compiler.
enable_language(C)
find_package(HDF5 REQUIRED COMPONENTS C)

# Source-relative paths used by tests and benchmarks (configs, shared real data).
set(RALLIES_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(RALLIES_SHARED_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../shared CACHE PATH "Folder with shared data")

include(cmake/RalliesModule.cmake)

add_subdirectory(src/core)
add_subdirectory(src/io)
add_subdirectory(src/physics)
add_subdirectory(src/sim)
add_subdirectory(src/viz)
add_subdirectory(src/label)
add_subdirectory(src/track)
add_subdirectory(src/repr)
add_subdirectory(src/eval)
add_subdirectory(apps/rallies)

if(RALLIES_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(RALLIES_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
